"""Kane, Ryan & Banerjee's spin-up against a geometrically exact peer code: Exudyn's ANCF cable.

The beam of configs/kane.yaml (10 m, EA 2.8e7 N, EI 1.4e4 N m^2, rhoA 1.2 kg/m, rigid hub, undamped)
spun up to omega_s = 6 rad/s in t_s = 15 s, 20 s in all. The peer is Exudyn's ObjectANCFCable2D
(Gerstmayr's absolute nodal coordinate cable: exact kinematics, Euler-Bernoulli), its clamped root
node driven along the hub law by four coordinate constraints, integrated by Exudyn's generalized-alpha
solver. Exudyn is not a dependency of rotbeam_env: `pip install exudyn` first.

Prints, in one run, the peak tip lag in the rotating frame (the most negative v(L)) and the wall time:
  * Exudyn at a converged setting (the reference: 40 elements, 1 ms steps);
  * Exudyn at its fastest setting that stays within 0.05 % of that reference (10 elements, 5 ms steps
    unless told otherwise);
  * rotbeam_env at its defaults (`rotbeam simulate configs/kane.yaml --law spinup --law-param omega_s=6
    --law-param t_s=15 --t-end 20`: the co-rotational energy, 20 elements, 10 ms steps, the config's trace
    of damping), at the peer's 10 elements (10 and 20 ms steps), and the moderate-rotation `full` energy at
    the defaults for contrast;
and the ratios of wall times and the peaks' relative errors against the reference.

    python benchmarks/peer.py [--peer-elements 10] [--peer-step 5e-3] [--repeat 3]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
import warnings
from pathlib import Path

import numpy as np

from rotbeam_env import simulate
from rotbeam_env.config import load_config
from rotbeam_env.laws import make_law

KANE = Path(__file__).resolve().parents[1] / "configs" / "kane.yaml"
OMEGA_S, T_S, T_END = 6.0, 15.0, 20.0


def exudyn_spinup(n_elem: int, h: float, config, abs_tol: float = 1e-6) -> tuple[np.ndarray, np.ndarray, float]:
    """Times (K,) [s] and tip lag v(L) (K,) [m] in the rotating frame of the ANCF cable spin-up, and the
    wall time of the solve [s] (model building excluded)."""
    import exudyn as exu
    from exudyn.itemInterface import (
        CoordinateConstraint,
        MarkerNodeCoordinate,
        NodePoint2DSlope1,
        NodePointGround,
        ObjectANCFCable2D,
        SensorNode,
    )

    sec, L = config.section, config.beam.length
    law = make_law("spinup", omega_s=OMEGA_S, t_s=T_S)
    Le = L / n_elem
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    m_ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))
    nodes = [mbs.AddNode(NodePoint2DSlope1(referenceCoordinates=[i * Le, 0.0, 1.0, 0.0])) for i in range(n_elem + 1)]
    for a, b in zip(nodes[:-1], nodes[1:]):
        mbs.AddObject(
            ObjectANCFCable2D(
                nodeNumbers=[a, b],
                physicsLength=Le,
                massPerLength=sec.rhoA,
                bendingStiffness=sec.EI,
                axialStiffness=sec.EA,
            )
        )

    # the root node's coordinates are displacements from its reference (0, 0, 1, 0): position R0 (cos, sin)
    # psi = 0 here (R0 = 0) and slope (cos psi - 1, sin psi)
    def psi(t):  # Kane's spin-up law in closed form (a Python float: the user function runs every iteration)
        if t >= T_S:
            return OMEGA_S * (t - 0.5 * T_S)
        k = T_S / (2.0 * math.pi)
        return OMEGA_S / T_S * (0.5 * t * t + k * k * (math.cos(t / k) - 1.0))

    for t in (0.3 * T_S, 0.9 * T_S, 1.1 * T_S):  # the same law as rotbeam_env's
        assert abs(psi(t) - float(law.evaluate(np.array([t]))[0][0])) <= 1e-12 * abs(psi(t)), t

    driven = {2: lambda t: np.cos(psi(t)) - 1.0, 3: lambda t: np.sin(psi(t))}
    for c in range(4):
        m = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=c))
        f = driven.get(c)
        uf = 0 if f is None else (lambda mbs_, t, item, offset, f=f: f(t))
        mbs.AddObject(CoordinateConstraint(markerNumbers=[m_ground, m], offset=0.0, offsetUserFunction=uf))
    sensor = mbs.AddSensor(
        SensorNode(nodeNumber=nodes[-1], storeInternal=True, outputVariableType=exu.OutputVariableType.Position)
    )
    mbs.Assemble()

    s = exu.SimulationSettings()
    s.timeIntegration.numberOfSteps = int(round(T_END / h))
    s.timeIntegration.endTime = T_END
    s.timeIntegration.verboseMode = 0
    s.timeIntegration.newton.useModifiedNewton = True
    # the default absolute tolerance (1e-10) lies below the rounding of the axial forces (EA eps ~ 1e-8 N):
    # Newton would stall there and the step size collapse
    s.timeIntegration.newton.absoluteTolerance = abs_tol
    s.timeIntegration.newton.relativeTolerance = 1e-8
    s.timeIntegration.generalizedAlpha.spectralRadius = 0.9
    s.solution.file.write = False
    s.solution.sensors.writePeriod = 0.01
    s.displayComputationTime = False
    s.displayStatistics = bool(int(__import__("os").environ.get("EXU_STATS", "0")))
    t0 = time.perf_counter()
    mbs.SolveDynamic(s)
    wall = time.perf_counter() - t0
    data = mbs.GetSensorStoredData(sensor)
    t, x, y = data[:, 0], data[:, 1], data[:, 2]
    p = law.evaluate(t)[0]
    return t, -np.sin(p) * x + np.cos(p) * y, wall


def ours(strain: str, *overrides: str) -> tuple[np.ndarray, np.ndarray, float]:
    """The same spin-up through `simulate` at the config's defaults but `overrides` (kernel load excluded)."""
    config = load_config(KANE, [f"model.strain={strain}", *overrides])
    law = make_law("spinup", omega_s=OMEGA_S, t_s=T_S)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = simulate.simulate(config, law, T_END, 0.01)
    return r.t, r.tip_v[:, 0], float(r.wall_s)


def peak(v: np.ndarray) -> float:
    return float(np.nanmin(v))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--peer-elements", type=int, default=10, help="ANCF elements of the timed peer run")
    ap.add_argument("--peer-step", type=float, default=5e-3, help="generalized-alpha step of the timed peer run [s]")
    ap.add_argument("--reference", type=int, nargs=2, default=[40, 1], metavar=("ELEMENTS", "STEP_MS"))
    ap.add_argument("--repeat", type=int, default=3, help="timed repetitions (medians are quoted)")
    args = ap.parse_args(argv)
    try:
        import exudyn  # noqa: F401
    except ImportError as e:
        raise SystemExit("benchmarks/peer.py needs Exudyn: pip install exudyn") from e
    config = load_config(KANE)

    _, v_ref, wall_ref = exudyn_spinup(args.reference[0], args.reference[1] * 1e-3, config)
    p_ref = peak(v_ref)
    rows = [(f"Exudyn ANCF, {args.reference[0]} el, h {args.reference[1]} ms (reference)", p_ref, wall_ref)]
    runs = [exudyn_spinup(args.peer_elements, args.peer_step, config) for _ in range(args.repeat)]
    wall_peer = statistics.median(r[2] for r in runs)
    rows.append((f"Exudyn ANCF, {args.peer_elements} el, h {args.peer_step * 1e3:g} ms", peak(runs[0][1]), wall_peer))
    ours("corotational")  # (loads the compiled kernels, if any, outside the timing)
    for strain, over, name in (
        ("corotational", (), "defaults (20 el, 10 ms)"),
        ("corotational", ("beam.elements=10",), "10 el, 10 ms"),
        ("corotational", ("beam.elements=10", "integrator.dt=0.02"), "10 el, 20 ms"),
        ("full", (), "defaults (20 el, 10 ms)"),
    ):
        res = [ours(strain, *over) for _ in range(args.repeat)]
        rows.append((f"rotbeam_env {strain}, {name}", peak(res[0][1]), statistics.median(r[2] for r in res)))

    print("| run | peak tip lag [m] | vs reference | wall [s] | peer / this |")
    print("|---|---|---|---|---|")
    for name, p, wall in rows:
        print(f"| {name} | {p:.5f} | {(p - p_ref) / abs(p_ref):+.2e} | {wall:.3f} | {wall_peer / wall:.2f} |")


if __name__ == "__main__":
    main()
