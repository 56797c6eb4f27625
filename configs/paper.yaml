# The paper's beam (Piovan & Sampaio; docs/model.md): the defaults of rotbeam_env.config.Config.
# Every key is written out. Units SI. Override any key with a dotted item such as beam.length=2.5 (configs/README.md).
beam:
  length: 1.0          # L [m]
  hub_radius: 0.2      # R0 [m] (L + R0 = 1.2 m, R0/L = 0.2)
  clamp_angle: 0.1     # alpha [rad], counter-clockwise positive
  elements: 20         # number of finite elements [-]
section:
  type: box            # thin-walled laminated box (docs/model.md)
  width: 0.03          # b [m], mid-line, along y (in the plane of rotation)
  height: 0.01         # h [m], mid-line, along z
  wall: 0.002          # e [m], 4 plies x 0.5 mm
  layup: [0, 0, 0, 0]  # ply angles [deg], inner to outer face; must be symmetric
  material: AS4/3501   # ply material name, or a mapping {E1 [Pa], E2 [Pa], G12 [Pa], nu12 [-], rho [kg/m^3]}
  shear_coefficient: energy   # kappa [-]: "energy" (thin-walled energy method, 0.6959 here) or a number > 0
hub:
  k_v: auto            # [N/m] on v(0): auto = 10^2 max K_ii (9.216e10 here, docs/model.md), rigid, or a number > 0
  k_theta: auto        # [N m/rad] on theta(0): auto, rigid, or a number > 0
damping:
  zeta: [0.01, 0.01]   # Rayleigh modal damping ratios of the first two non-rotating modes [-], each in [0, 1)
model:
  nonlinear: true      # geometrically non-linear strain energy
  strain: corotational # corotational (geometrically exact in the plane: docs/large_motion.md); full (cubic +
                       # quartic terms) or cubic (the paper's U_DR): the paper's moderate-rotation energies
  membrane: point      # point (the paper's) or average: the element-mean membrane strain, against membrane locking (needs full; corotational has no locking)
integrator:
  dt: auto             # time step [s]: auto or a number > 0
  rtol: 1.0e-6         # tolerance of the end-of-step solve [-], in (0, 1)
  max_iter: 8          # iterations per step [-], integer >= 1
  rebase_angle: .inf   # [rad]: rebase the modes on the deformed tangent past this rotation; .inf: never (docs/integrator.md)
payload:
  mass: 0.0            # m_p [kg] of a rigid body centred on the tip (docs/payload.md), >= 0; 0: none
  inertia: 0.0         # J_p [kg m^2] about its own centre, >= 0
