"""Agents: rule and classical baseline policies, the Stable-Baselines3 adapter and training (RL libraries are imported only here).

rotbeam_env does not import this package: it finds the policies by name through the entry-point
group rotbeam_env.policies (pyproject.toml; rotbeam_env.policy_registry), saved runs through
rotbeam_env.policy_loaders, and the `rotbeam train` subcommand through rotbeam_env.commands.
Modules: rule (the base of the rule policies), policies, shaping, lqr, residual, sb3, train,
trained (saved and shipped runs; trained_policies/ is package data), cli.
"""
