"""Figures people look at: tip-displacement histories and Campbell diagrams (matplotlib, Agg)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def tip_history(sim, title: str = ""):
    """Tip lateral displacement v(L, t) [mm] with the hub acceleration psi'' on a second axis."""
    fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    ax.plot(sim.t, 1e3 * sim.tip_v, lw=0.9, color="C0")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tip lateral displacement v(L, t) [mm]", color="C0")
    ax.grid(alpha=0.3)
    ax2 = ax.twinx()
    ax2.plot(sim.t, sim.psi_ddot, lw=0.8, color="C3", alpha=0.6)
    ax2.set_ylabel("hub acceleration [rad/s²]", color="C3")
    ax.set_title(title)
    return fig


def campbell(speeds: np.ndarray, freqs: np.ndarray, kinds) -> plt.Figure:
    """Frequencies [Hz] against hub speed [rad/s]; bending solid, axial dashed; the 1x per-rev line."""
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    kinds = np.asarray(kinds)
    for j in range(freqs.shape[1]):
        axial = np.mean(kinds[:, j] == "axial") > 0.5
        ax.plot(
            speeds,
            freqs[:, j],
            "--" if axial else "-",
            color="C1" if axial else "C0",
            label=("axial" if axial else "bending")
            if j == 0 or axial != (np.mean(kinds[:, j - 1] == "axial") > 0.5)
            else None,
        )
    ax.plot(speeds, speeds / (2 * np.pi), ":", color="k", lw=0.8, label="1 per rev")
    ax.set_xlabel("hub speed [rad/s]")
    ax.set_ylabel("frequency [Hz]")
    ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    ax.legend()
    return fig


def study_bands(data, title: str = "", window: tuple[float, float] | None = None):
    """Monte Carlo tip response: sample mean, pointwise band and the mean-model response (the paper's figures).

    `window` (t0, t1) [s]: a detail of that time window (Fig. 8(b)).
    """
    t = data["t"]
    fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    level = float(data["level"])
    ax.fill_between(
        t, 1e3 * data["low"], 1e3 * data["high"], color="C0", alpha=0.3, lw=0, label=f"{100 * level:g} % band"
    )
    ax.plot(t, 1e3 * data["mean"], color="C0", lw=0.9, label="sample mean")
    ax.plot(t, 1e3 * data["mean_model"], color="k", lw=0.6, ls="--", label="mean model")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tip lateral displacement [mm]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    ax.set_title(title, fontsize=9)
    if window is not None:
        sel = (t >= window[0]) & (t <= window[1])
        ax.set_xlim(*window)
        lo, hi = 1e3 * np.min(data["low"][sel]), 1e3 * np.max(data["high"][sel])
        pad = 0.05 * (hi - lo + 1e-30)
        ax.set_ylim(lo - pad, hi + pad)
    return fig


def study_convergence(data, title: str = ""):
    """Mean-square convergence function of Eq. 37 against the number of samples."""
    conv = data["convergence"]
    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    ax.plot(np.arange(1, conv.size + 1), conv / conv[-1], color="C0", label="full dof vector")
    if "convergence_tip" in data:
        tip = data["convergence_tip"]
        ax.plot(np.arange(1, tip.size + 1), tip / tip[-1], color="C1", lw=0.9, label="tip displacement only")
    ax.axhspan(0.99, 1.01, color="0.85", zorder=0, label="±1 % of the final value")
    ax.set_xlabel("number of samples N")
    ax.set_ylabel("conv(N) / conv(N_MS)  (Eq. 37)")
    ax.legend()
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=9)
    return fig
