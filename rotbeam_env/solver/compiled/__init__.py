"""The integrator's compiled hot path (numba): one uniform step of every sample per call.

`jit` (the decorator and the cache guard), `model` (rho, the Newton Jacobian), `strain` (the
strain energy at a point), `corotational` (the co-rotational element's force, tangent and
small-strain record), `propagator` (exact propagators of one mode), `lu` (small dense LU), `dense`
(dense output), `step` (the step kernel, in stages), `sharing` (how a batch is shared out over the
cores: threads, OpenMP's spin, helper threads) and `bridge`, the one place that packs a Stepper's
state for the kernels. Each kernel mirrors a numpy function of `rotbeam_env.solver`, which stays
the reference (the tests compare whole runs).
"""
