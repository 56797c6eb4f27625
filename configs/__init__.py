"""The shipped configurations, installed as package data of `rotbeam_env.configs` (see rotbeam_env.resources)."""
