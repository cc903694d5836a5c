"""Agents: the WAN and V-SLAM baselines, frontier exploration, and (later) the PPO-based PiPRL and NPRL."""
