# Kane, Ryan & Banerjee (1987) spin-up beam: a uniform Euler-Bernoulli cantilever on a rigid hub.
# Units SI. Section constants given directly (no laminate).
beam:
  length: 10.0         # L [m]
  hub_radius: 0.0      # R0 [m]
  clamp_angle: 0.0     # alpha [rad]
  elements: 20         # number of finite elements [-]
section:
  type: direct         # section constants J_ij given directly (docs/model.md)
  EA: 2.8e+7           # J11E [N]
  EI: 1.4e+4           # J22E [N m^2]
  GAs: .inf            # J11G [N]; inf = Euler-Bernoulli limit (no shear deformation)
  rhoA: 1.2            # J11rho, mass per length [kg/m]
  rhoI: 0.0            # J22rho, rotary inertia per length [kg m]; 0 = none
  EI4: 0.0             # J33E [N m^4], quartic terms of the full model
  GI: 0.0              # J22G [N m^2], quartic terms of the full model
hub:
  k_v: rigid           # [N/m]: dof v(0) removed
  k_theta: rigid       # [N m/rad]: dof theta(0) removed
damping:
  # Kane's beam is undamped. This trace of stiffness-proportional damping (eta1 ~ 3e-7 1/s, eta2 =
  # 8.4e-6 s: 0.0016 % and 0.01 % on modes 1, 2, 0.3 % on the first axial mode, 7-14 % on the
  # stiffest modes of 10-20 elements) keeps their undamped ringing from aliasing into bending in the
  # 10 ms step. It moves the peak tip lag by 3e-4 (Radau, 10 elements). Undamped, [0, 0], run
  # `rotbeam_env.reference.radau` or a 2 ms step at 10 elements (docs/large_motion.md)
  zeta: [1.6e-5, 1.0e-4]  # [-]
model:
  nonlinear: true      # geometrically non-linear strain energy
  strain: corotational # corotational (geometrically exact in the plane: docs/large_motion.md), full or cubic
  membrane: point      # point or average (the element-mean membrane strain, against membrane locking)
integrator:
  dt: auto             # time step [s]: auto or a number > 0
  rtol: 1.0e-6         # tolerance of the end-of-step solve [-], in (0, 1)
  max_iter: 8          # iterations per step [-], integer >= 1
  rebase_angle: .inf   # [rad]: rebase the modes on the deformed tangent past this rotation; .inf: never (docs/integrator.md)
