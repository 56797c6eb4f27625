"""Agents: rule and classical baseline policies, the Stable-Baselines3 adapter and training (RL libraries are imported only here)."""
