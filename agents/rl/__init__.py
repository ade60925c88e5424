"""Reinforcement learning on the crossing-design environments with stable-baselines3 (torch)."""

from .factory import ALGOS, make_env, make_vec_env

__all__ = ["ALGOS", "make_env", "make_vec_env"]
