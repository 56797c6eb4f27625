"""Time integration of Eq. 28: the exponential modal integrator (`stepper.Stepper`), batched over
samples, and its pieces (exact propagators, dense output, chord Newton, retry in halves, validity
tracking, replacement of samples).

This package is the numpy reference; `solver.compiled` holds the numba step that runs the same
arithmetic, reached only through its bridge (`compiled.bridge`). Takes the model of
`rotbeam_env.fem`; serves `rotbeam_env.simulate` and the environments' plant.
"""
