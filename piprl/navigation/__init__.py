"""Navigation: the WIN tasks, the Fast-Marching planner, the local controller and the waypoint Option."""
