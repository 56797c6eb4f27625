"""Finite-element model of the rotating beam: the element, its assembly, the strain energies, the
assembled model (M, K, G, loads, internal force, tangent) and its modal analysis.

Takes section constants from `rotbeam_env.section`; gives `rotbeam_env.solver` the matrices and
the nonlinear force it integrates (Eq. 28).
"""
