"""Uncertainty quantification: the maximum-entropy probability model (Eqs. 33-34), Monte Carlo
statistics and convergence (Eq. 37), resumable Monte Carlo runs, the paper's studies as files, and
global sensitivity indices.

Built on `rotbeam_env.simulate`; `rotbeam_env.cli` exposes it as `rotbeam study`, `report` and
`sensitivity`.
"""
