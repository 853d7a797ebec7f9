"""Matplotlib plots of scenario logs and of the capture region (Figs. 5-6).

No backend is forced: headless runs fall back to Agg, notebooks keep their inline backend.
"""

import pathlib

import matplotlib.pyplot as plt
import numpy as np

from m2v2.analysis.signal_logs import SignalLogs
from m2v2.model import JOINT_NAMES


def plot_state_estimate(logs: SignalLogs, ax_com, ax_vel, ax_height) -> None:
    """CoM position and velocity (x, y), and pelvis height: estimate vs truth."""
    t = logs.t("com_true")
    for k, label in ((0, "x"), (1, "y")):
        ax_com.plot(t, logs["com_true"][:, k], label=f"CoM {label} true")
        ax_com.plot(logs.t("com_estimated"), logs["com_estimated"][:, k], "--", label=f"CoM {label} est.")
        ax_vel.plot(t, logs["com_velocity_true"][:, k], label=f"v {label} true")
        ax_vel.plot(logs.t("com_velocity_estimated"), logs["com_velocity_estimated"][:, k], "--",
                    label=f"v {label} est.")
    ax_com.set_ylabel("CoM [m]")
    ax_vel.set_ylabel("CoM velocity [m/s]")
    ax_height.plot(logs.t("plant_state"), logs["plant_state"][:, 6], label="pelvis z true")
    ax_height.plot(logs.t("estimated_state"), logs["estimated_state"][:, 6], "--", label="pelvis z est.")
    ax_height.set_ylabel("height [m]")
    for ax in (ax_com, ax_vel, ax_height):
        ax.legend(fontsize=7, ncol=2)
        ax.grid(True, alpha=0.3)


def plot_balance(logs: SignalLogs, path: pathlib.Path, title: str = "") -> pathlib.Path:
    """ICP vs desired ICP, desired vs measured CoP, support fractions, state and margin."""
    fig, axes = plt.subplots(5, 1, figsize=(9, 12), sharex=True)
    t = logs.t("icp")
    for k, label in ((0, "x"), (1, "y")):
        axes[k].plot(t, logs["icp"][:, k], label=f"ICP {label}")
        axes[k].plot(t, logs["desired_icp"][:, k], "--", label=f"desired ICP {label}")
        axes[k].plot(t, logs["desired_cop"][:, k], ":", label=f"desired CoP {label}")
        axes[k].plot(logs.t("measured_cop"), logs["measured_cop"][:, k], alpha=0.6, lw=0.8,
                     label=f"measured CoP {label}")
        axes[k].set_ylabel(f"{label} [m]")
    axes[2].plot(t, logs["leg_support_fractions"][:, 0], label="w left")
    axes[2].plot(t, logs["leg_support_fractions"][:, 1], label="w right")
    axes[2].plot(t, logs["controller_state"][:, 0] / 8.0, "k", lw=0.8, label="controller state / 8")
    axes[2].set_ylabel("fraction")
    if "capturability_margin" in logs.data:   # a controller without capture regions has none
        axes[3].plot(t, logs["capturability_margin"][:, 0], color="tab:red")
    axes[3].set_ylabel("1-step margin [m$^2$]")
    axes[4].plot(logs.t("push_force"), np.linalg.norm(logs["push_force"], axis=1), color="k")
    axes[4].set_ylabel("|push| [N]")
    axes[4].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, ncol=2)
    fig.suptitle(f"{title}: balance")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_scenario(logs: SignalLogs, name: str, out_dir: pathlib.Path) -> list[pathlib.Path]:
    """Writes overview.png (state estimate, push force) and torques.png; returns the paths."""
    files = []
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    plot_state_estimate(logs, axes[0], axes[1], axes[2])
    axes[3].plot(logs.t("push_force"), np.linalg.norm(logs["push_force"], axis=1), color="k")
    axes[3].set_ylabel("|push force| [N]")
    axes[3].set_xlabel("time [s]")
    axes[3].grid(True, alpha=0.3)
    fig.suptitle(f"{name}: state estimate vs truth")
    fig.tight_layout()
    files.append(out_dir / "overview.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

    if "icp" in logs.data:
        files.append(plot_balance(logs, out_dir / "balance.png", name))

    fig, axes = plt.subplots(3, 4, figsize=(13, 7), sharex=True)
    for i, ax in enumerate(axes.T.flat):
        ax.plot(logs.t("desired_torque"), logs["desired_torque"][:, i], label="desired")
        ax.plot(logs.t("applied_torque"), logs["applied_torque"][:, i], "--", label="applied (SEA)")
        ax.set_title(JOINT_NAMES[i], fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.supylabel("joint torque [N m]")
    fig.supxlabel("time [s]")
    fig.tight_layout()
    files.append(out_dir / "torques.png")
    fig.savefig(files[-1], dpi=100)
    plt.close(fig)
    return files


def plot_signals(logs: SignalLogs, names: list[str], path: pathlib.Path, title: str = "") -> pathlib.Path:
    """One panel per signal against time, every component of it; writes `path`. Raises
    KeyError naming a signal that was not logged."""
    for name in names:
        logs[name]
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.2 * len(names) + 1), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names, strict=True):
        data = logs[name]
        for k in range(data.shape[1]):
            ax.plot(logs.t(name), data[:, k], lw=0.9, label=f"[{k}]" if data.shape[1] > 1 else None)
        ax.set_ylabel(name, fontsize=8)
        ax.grid(True, alpha=0.3)
        if 1 < data.shape[1] <= 12:
            ax.legend(fontsize=6, ncol=min(data.shape[1], 6))
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _fill(ax, geom, **kw):
    from m2v2.capturability.geometry import polygons_of
    for i, poly in enumerate(polygons_of(geom)):
        x, y = poly.exterior.xy
        ax.fill(x, y, **({**kw, "label": kw.get("label") if i == 0 else None}))


def plot_capture_polygons(ax, S, cp, A=None, title: str = "Fig. 5: Algorithm 1") -> None:
    """Fig. 5: support polygon S, allowable regions A, ICP, visible vertices q_i, predicted
    ICPs p_i, the bounding lines through them, and C_P."""
    if A is not None:
        for i, a in enumerate(A):
            _fill(ax, a, facecolor="none", edgecolor="0.6", linestyle=":", label="A" if i == 0 else None)
    _fill(ax, S, facecolor="0.85", edgecolor="k", label="support polygon S")
    for i, c in enumerate(cp.C_P):
        _fill(ax, c, facecolor="tab:green", alpha=0.35, edgecolor="tab:green", label="$C_P$" if i == 0 else None)
    r = cp.icp
    if len(cp.visible):
        Q, P = cp.visible, cp.predicted
        for q, p in zip(Q, P):
            ax.plot([q[0], p[0] + 2 * (p[0] - q[0])], [q[1], p[1] + 2 * (p[1] - q[1])], color="tab:gray", lw=0.6)
        ax.plot(P[:, 0], P[:, 1], "-o", color="tab:orange", ms=4, label="$p_i$ (ICP at $t_{s,min}$)")
        ax.plot(Q[:, 0], Q[:, 1], "s", color="tab:blue", ms=5, label="visible $q_i$")
        for i, q in enumerate(Q):
            ax.annotate(f"$q_{i}$", q, textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.plot(*r, "r*", ms=12, label="ICP $r_{ic}$")
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(True, alpha=0.3)


def plot_capture_region(ax, S, cp, C, reference, title: str = "Fig. 6: capture region") -> None:
    """Fig. 6: C_P, C_P offset by r_max, the l_max disk about the contact reference point,
    and their intersection, the 1-step capture region C."""
    from shapely.ops import unary_union

    from m2v2.capturability.geometry import disk
    _fill(ax, S, facecolor="0.85", edgecolor="k", label="support polygon")
    if cp.C_P:
        grown = unary_union([c.buffer(cp.r_max) for c in cp.C_P])
        _fill(ax, grown, facecolor="none", edgecolor="tab:green", linestyle="--", label="$C_P$ offset by $r_{max}$")
    for i, c in enumerate(cp.C_P):
        _fill(ax, c, facecolor="tab:green", alpha=0.2, edgecolor="none", label="$C_P$" if i == 0 else None)
    _fill(ax, disk(reference, cp.l_max, 32), facecolor="none", edgecolor="tab:purple", linestyle="-.",
          label="$l_{max}$ disk")
    _fill(ax, C, facecolor="tab:red", alpha=0.4, edgecolor="tab:red", label=f"C (area {C.area:.3f} m$^2$)")
    ax.plot(*cp.icp, "r*", ms=12, label="ICP")
    ax.plot(*reference, "k+", ms=10, label="contact reference point")
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(True, alpha=0.3)
