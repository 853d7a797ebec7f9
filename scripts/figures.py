"""Regenerates the README's gallery of the paper's figures into docs/figures/ (PNG):

    python scripts/figures.py [--out docs/figures] [--only 5,15,16]

  fig05_06_capture_region.png  Figs. 5-6: Algorithm 1's capture polygons and the capture region
  fig14_push_recovery.png      Fig. 14: the push recovery in Meshcat with the overlays (frames)
  fig14_push_recovery_overhead.png  cf. Fig. 14: the recovery step seen from above (simulated)
  fig15_balance_push.png       Fig. 15: push force and 1-step capturability margin
  fig16_walking.png            Fig. 16: flat-ground walking in Meshcat (frames)
  fig16_walking_overhead.png   cf. Fig. 16: flat-ground walking from above

The Meshcat frames need Node.js with playwright-core and Chromium (scripts/snapshots.js);
without them those two files are skipped, and the script says why.

Figs. 5-6 are computed directly (no simulation); 14-15 rerun diagrams/balance_push.yaml
(5.5 s) and 16 runs diagrams/walk.yaml for 9 s (estimator in the loop, as every scenario).
Runs from any working directory.
"""

import argparse
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # runnable from any working directory, installed or not

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

DPI = 80   # modest PNGs (~50-100 kB) for the README


def fig05_06(out: pathlib.Path) -> pathlib.Path:
    from shapely.geometry import box

    from m2v2.analysis.plotting import plot_capture_polygons, plot_capture_region
    from m2v2.capturability.capture_region import CaptureRegionParams, capture_polygons, capture_region, omega0_of
    from m2v2.control.support_geometry import controller_plant
    from m2v2.model import SOLE_HALF_WIDTH, SOLE_X, Posture, contact_reference_point_in_foot, nominal_com_height

    plant = controller_plant()
    params = CaptureRegionParams(z0=nominal_com_height(plant, plant.GetModelInstanceByName("m2v2"), Posture()))
    foot = box(SOLE_X[0], -SOLE_HALF_WIDTH, SOLE_X[1], SOLE_HALF_WIDTH)   # the stance sole, ankle at 0
    reference = contact_reference_point_in_foot()[:2]
    icp = np.array([0.30, 0.12])                                         # pushed forward and left
    cp = capture_polygons(foot, icp, [box(-1.5, -1.5, 1.5, 1.5)], 0.25, omega0_of(params.z0),
                          params.r_max, params.l_max)
    C = capture_region(cp, reference)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6))
    plot_capture_polygons(axes[0], foot, cp, title="Fig. 5: Algorithm 1 (ICP 0.25 s before the step)")
    axes[0].set_xlim(-0.2, 1.0)
    axes[0].set_ylim(-0.4, 0.8)
    plot_capture_region(axes[1], foot, cp, C, reference, title=f"Fig. 6: capture region ({C.area:.3f} m$^2$)")
    axes[1].set_xlim(-0.7, 0.8)
    axes[1].set_ylim(-0.6, 0.7)
    fig.tight_layout()
    return _save(fig, out / "fig05_06_capture_region.png")


def _run(scenario, html_dir: pathlib.Path | None):
    """Runs `scenario`, with a Meshcat replay in `html_dir` if given; returns its logs."""
    from m2v2.experiments.runner import run_scenario
    result = run_scenario(scenario, out_dir=html_dir, meshcat_html=html_dir is not None, plots=False)
    print(result.summary())
    return result


def _snapshot_tools() -> str | None:
    """Why Meshcat snapshots cannot be taken here (None if they can): Node.js with
    playwright-core, and Chromium."""
    import os
    import shutil
    import subprocess
    if not shutil.which("node"):
        return "no Node.js ('node')"
    if not os.path.exists(os.environ.get("CHROMIUM", "/usr/bin/chromium")):
        return "no Chromium (apt-get install chromium, or CHROMIUM=/path)"
    if subprocess.run(["node", "-e", "require.resolve('playwright-core')"], capture_output=True).returncode:
        return "no playwright-core for Node (npm install playwright-core; NODE_PATH=.../node_modules)"
    return None


def snapshot_strip(html: pathlib.Path, shots: list[dict], path: pathlib.Path, title: str) -> pathlib.Path:
    """Frames of a Meshcat replay (scripts/snapshots.js) side by side, each labelled with its
    time, as the paper's image sequences (Figs. 14, 16)."""
    import json
    import subprocess
    import tempfile

    from PIL import Image
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(["node", str(ROOT / "scripts" / "snapshots.js"), str(html), f"{tmp}/shot", json.dumps(shots)],
                       check=True)
        frames = [Image.open(f"{tmp}/shot_{i}.png").convert("RGB") for i in range(len(shots))]
        fig, axes = plt.subplots(1, len(frames), figsize=(1.9 * len(frames), 3.0))
        for ax, im, s in zip(axes, frames, shots):
            w, h = im.size
            ax.imshow(im.crop((w // 5, h // 10, w - w // 5, h - h // 8)))   # the robot, not the sky
            ax.set_axis_off()
            ax.set_title(f"t = {s['t']:.2f} s", fontsize=9)
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        return _save(fig, path)


def fig14_15(out: pathlib.Path) -> list[pathlib.Path]:
    import tempfile

    from m2v2.control.gait import ControllerState
    from m2v2.experiments.scenario import load_scenario
    from m2v2.model import Side
    scenario = load_scenario(ROOT / "diagrams" / "balance_push.yaml", data="duration: 5.5")
    missing = _snapshot_tools()
    html_dir = pathlib.Path(tempfile.mkdtemp()) if missing is None else None
    logs = _run(scenario, html_dir).logs
    push = scenario.pushes[0]
    t = logs.t("capturability_margin")
    state = logs["controller_state"][:, 0]
    stopped = t[(state == ControllerState.STOP_IN_DOUBLE_SUPPORT) & (logs["steps_taken"][:, 0] > 0)]
    t_stop = stopped[0] if len(stopped) else t[-1]

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    a1.plot(logs.t("push_force"), np.linalg.norm(logs["push_force"], axis=1), "k")
    a1.set_ylabel("|disturbance force| [N]")
    a2.plot(t, np.where(t < t_stop, logs["capturability_margin"][:, 0], np.nan), color="tab:red")
    a2.set_ylabel("1-step capturability\nmargin [m$^2$]")
    a2.set_xlabel("time [s]")
    for ax in (a1, a2):
        ax.axvspan(t_stop, t[-1], color="0.85", label="stop in double support")
        ax.grid(alpha=0.3)
    a2.legend(loc="upper left", fontsize=8)
    a2.set_xlim(push.start - 1.0, t[-1])
    a1.set_title(f"Fig. 15 (simulated): {np.linalg.norm(push.impulse_vector()):.0f} N s push on one leg")
    fig.tight_layout()
    files = [_save(fig, out / "fig15_balance_push.png")]

    feet = logs["foot_reference_points"].reshape(-1, 2, 3)
    tt = logs.t("step_target")
    stepping = np.flatnonzero(np.isfinite(logs["step_target"][:, 0]))
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    if len(stepping):
        k = stepping[len(stepping) // 3]
        v = logs["capture_region_vertices"][k]
        pts = v[1:1 + 2 * int(v[0])].reshape(-1, 2)
        ax.fill(pts[:, 0], pts[:, 1], color="tab:red", alpha=0.3, label=f"capture region at {tt[k]:.2f} s")
    for k, style, label in ((np.searchsorted(tt, push.start), "-", "feet before the push"),
                            (-1, "--", "feet at the end")):
        for side in Side:
            c = feet[k, side, :2]
            ax.add_patch(plt.Rectangle((c[0] - 0.11, c[1] - 0.055), 0.22, 0.11, fill=False, ls=style,
                                       label=label if side == Side.LEFT else None))
    seg = tt > push.start - 0.2
    ax.plot(logs["icp"][seg, 0], logs["icp"][seg, 1], "r-", lw=1, label="ICP")
    ax.plot(logs["desired_cop"][seg, 0], logs["desired_cop"][seg, 1], "b.", ms=1, label="desired CoP")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    ax.set_xlim(-0.3, 0.7)
    ax.set_ylim(-0.5, 0.4)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("cf. Fig. 14: the recovery step from above")
    fig.tight_layout()
    files.append(_save(fig, out / "fig14_push_recovery_overhead.png"))
    if html_dir is None:
        print(f"no fig14_push_recovery.png (Meshcat snapshots): {missing}")
        return files
    camera = {"camera": [0.9, 1.8, 1.4], "target": [0.2, -0.05, 0.45]}   # from the left: the push is seen
    files.append(snapshot_strip(html_dir / "replay.html", [
        {"t": t, **camera} for t in (push.start - 0.1, push.start + 0.1, push.start + 0.25, push.start + 0.4,
                                     push.start + 0.6, push.start + 1.5)],
        out / "fig14_push_recovery.png", "Fig. 14 (simulated): pushed at the hips while on one leg, one step "
        "(red: capture region, blue: support polygon, orange: step target, magenta: push)"))
    return files


def fig16(out: pathlib.Path) -> pathlib.Path:
    import tempfile

    from m2v2.experiments.scenario import load_scenario
    from m2v2.model import Side

    scenario = load_scenario(ROOT / "diagrams" / "walk.yaml", data=["duration: 9.0"])
    missing = _snapshot_tools()
    html_dir = pathlib.Path(tempfile.mkdtemp()) if missing is None else None
    result = _run(scenario, html_dir)
    logs = result.logs
    t = logs.t("foot_reference_points")
    feet = logs["foot_reference_points"].reshape(-1, 2, 3)
    stance = logs["legs_in_stance"]
    fig, ax = plt.subplots(figsize=(10, 2.9))
    for side, color in ((Side.LEFT, "tab:blue"), (Side.RIGHT, "tab:orange")):
        ax.plot(feet[:, side, 0], feet[:, side, 1], ":", color=color, lw=0.8)
        down = np.flatnonzero(np.diff(stance[:, side]) > 0.5) + 1   # touchdowns
        for k in np.r_[0, down]:
            c = feet[k, side, :2]
            ax.add_patch(plt.Rectangle((c[0] - 0.11, c[1] - 0.055), 0.22, 0.11, fill=False, color=color))
    ax.plot(logs["icp"][:, 0], logs["icp"][:, 1], "r--", lw=1, label="ICP")
    com = logs["com_true"]
    ax.plot(com[:, 0], com[:, 1], "k-", lw=1, label="CoM")
    walked = t > 1.0
    speed = (com[walked][-1, 0] - com[walked][0, 0]) / (t[walked][-1] - t[walked][0])
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"cf. Fig. 16 (simulated): {result.steps_taken} steps in "
                 f"{t[-1] - 1.0:.0f} s, {speed:.2f} m/s average")
    fig.tight_layout()
    files = [_save(fig, out / "fig16_walking_overhead.png")]
    if html_dir is None:
        print(f"no fig16_walking.png (Meshcat snapshots): {missing}")
        return files
    shots = []
    for tk in (1.5, 3.0, 4.5, 6.0, 7.5, 9.0):
        x = float(np.interp(tk, t, com[:, 0]))
        shots.append({"t": tk, "camera": [x + 0.6, 1.7, 1.2], "target": [x, 0.0, 0.45]})
    files.append(snapshot_strip(html_dir / "replay.html", shots, out / "fig16_walking.png",
                                "Fig. 16 (simulated): walking on flat ground, every 1.5 s"))
    return files


def _save(fig, path: pathlib.Path) -> pathlib.Path:
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB)")
    return path


FIGURES = {"5": fig05_06, "6": fig05_06, "14": fig14_15, "15": fig14_15, "16": fig16}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(ROOT / "docs" / "figures"))
    parser.add_argument("--only", help="comma-separated figure numbers (default: all)")
    args = parser.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    wanted = args.only.split(",") if args.only else list(FIGURES)
    unknown = [n for n in wanted if n not in FIGURES]
    if unknown:
        parser.error(f"no figure {', '.join(unknown)}; figures: {', '.join(FIGURES)}")
    done = []
    for n in wanted:
        if FIGURES[n] not in done:
            FIGURES[n](out)
            done.append(FIGURES[n])


if __name__ == "__main__":
    main()
