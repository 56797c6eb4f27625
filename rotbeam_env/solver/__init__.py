"""Time integration of Eq. 28: the exponential modal integrator (`stepper.Stepper`), batched over
samples, and its pieces: the state by group (`state`), rho and its Jacobian (`rho`), exact
propagators (`propagator`, `step_propagators`), one numpy step (`substep`), chord Newton
(`newton`), dense output (`dense`), retry in halves (`retry`), validity tracking (`tracking`), the
modes rebased on a deformed state's tangent for large deflection (`rebase`) and the replacement of
samples (`samples`).

This package is the numpy reference; `solver.compiled` holds the numba step that runs the same
arithmetic on the same state objects. `backend` is the one numpy module that reaches it: it makes
a Stepper's compiled stepper (`compiled.bridge`) and tells whether the compiled path is enabled.
Takes the model of `rotbeam_env.fem`; serves `rotbeam_env.simulate` and the environments' plant.
"""
