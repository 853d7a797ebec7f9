"""Matplotlib plots of scenario logs (Agg backend: works without a display)."""

from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from m2v2.model import JOINT_NAMES  # noqa: E402
from m2v2.signal_logs import SignalLogs  # noqa: E402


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


def plot_scenario(logs: SignalLogs, built, out_dir: pathlib.Path) -> list[pathlib.Path]:
    """Writes overview.png (state estimate, push force) and torques.png; returns the paths."""
    files = []
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    plot_state_estimate(logs, axes[0], axes[1], axes[2])
    axes[3].plot(logs.t("push_force"), np.linalg.norm(logs["push_force"], axis=1), color="k")
    axes[3].set_ylabel("|push force| [N]")
    axes[3].set_xlabel("time [s]")
    axes[3].grid(True, alpha=0.3)
    fig.suptitle(f"{built.scenario.name}: state estimate vs truth")
    fig.tight_layout()
    files.append(out_dir / "overview.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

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
