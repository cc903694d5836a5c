"""piprl: physics-informed, program-guided reinforcement learning for wireless indoor navigation."""

__version__ = "0.1.0"
