"""PNG plots of a run and of a comparison (matplotlib, no screen needed)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return Path(path)


def run_plots(results, spec: dict, out_dir, waypoints=None, label: str = "") -> list:
    """Path against the waypoints (Fig. 3), joint tracking (Fig. 4), torques (Fig. 5),
    tracking error (Fig. 6) and reference jerk."""
    plt = _plt()
    out_dir = Path(out_dir)
    t = results.time
    ref, meas = results.vector(spec["reference"]), results.vector(spec["measured"])
    tau = results.vector(spec["torque"])
    files = []
    if "position" in spec:
        fig, ax = plt.subplots(figsize=(5.5, 5))
        p = np.stack([results.column(n) for n in spec["position"]], axis=1)
        if waypoints is not None:
            w = np.asarray(waypoints)
            ax.plot(w[:, 0] * 1e3, w[:, 1] * 1e3, "k--o", ms=3, lw=0.8, label="waypoints")
        if "reference_position" in spec:
            r = np.stack([results.column(n) for n in spec["reference_position"]], axis=1)
            ax.plot(r[:, 0] * 1e3, r[:, 1] * 1e3, lw=1.0, label="reference")
        ax.plot(p[:, 0] * 1e3, p[:, 1] * 1e3, lw=1.0, label="platform")
        ax.set(xlabel="x [mm]", ylabel="y [mm]", title=f"End-effector path {label}", aspect="equal")
        ax.legend(fontsize=8)
        files.append(_save(fig, out_dir / "path.png"))
    for name, data, ylabel, title in (
            ("tracking.png", (ref, meas), "theta [rad]", "Joint tracking"),
            ("torque.png", (tau,), "tau [N*m]", "Joint torque"),
            ("tracking_error.png", (ref - meas,), "error [rad]", "Tracking error theta_ref - theta")):
        fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        for j, ax in enumerate(axes):
            for k, series in enumerate(data):
                ax.plot(t, series[:, j], lw=0.9, label=["reference", "measured"][k] if len(data) > 1 else None)
            ax.set_ylabel(f"joint {j + 1}\n{ylabel}")
            ax.grid(alpha=0.3)
        if len(data) > 1:
            axes[0].legend(fontsize=8)
        axes[0].set_title(f"{title} {label}")
        axes[-1].set_xlabel("t [s]")
        files.append(_save(fig, out_dir / name))
    if "reference_acceleration" in spec:
        acc = results.vector(spec["reference_acceleration"])
        jerk = np.diff(acc, axis=0) / results.step_size_s
        fig, ax = plt.subplots(figsize=(8, 3.5))
        for j in range(3):
            ax.plot(t[1:], jerk[:, j], lw=0.8, label=f"joint {j + 1}")
        ax.set(xlabel="t [s]", ylabel="jerk [rad/s^3]", title=f"Reference jerk {label}")
        ax.legend(fontsize=8)
        files.append(_save(fig, out_dir / "reference_jerk.png"))
    return files


def comparison_plots(runs: dict, spec: dict, out_dir) -> list:
    """Overlay of the methods' tracking error and torque per joint."""
    plt = _plt()
    files = []
    for name, key, ylabel in (("compare_error.png", "error", "error [rad]"),
                              ("compare_torque.png", "torque", "tau [N*m]")):
        fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        for mode, res in runs.items():
            data = (res.vector(spec["reference"]) - res.vector(spec["measured"]) if key == "error"
                    else res.vector(spec["torque"]))
            for j, ax in enumerate(axes):
                ax.plot(res.time, data[:, j], lw=0.8, label=mode)
                ax.set_ylabel(f"joint {j + 1}\n{ylabel}")
        axes[0].legend(fontsize=8)
        axes[0].set_title("Cartesian-only planning vs combined planning")
        axes[-1].set_xlabel("t [s]")
        files.append(_save(fig, Path(out_dir) / name))
    return files


def bode_plot(loops, gains, out_path):
    """Bode plot of the joint loops L = C P: continuous (solid) and sampled with hold (dashed)."""
    import control as ct

    plt = _plt()
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    h = gains.sample_time
    w = np.logspace(-1, np.log10(0.8 * np.pi / h), 600)   # up to 80 % of the Nyquist frequency
    z = ct.tf([1.0, 0.0], [1.0], h)
    for loop in loops:
        j = loop.joint - 1
        plant = ct.tf([1.0], [loop.inertia, 0.0, loop.stiffness])
        s = ct.tf("s")
        c_s = gains.Kp[j] + gains.Ki[j] / s + gains.Kd[j] * s
        c_z = gains.Kp[j] + gains.Ki[j] * h * z / (z - 1) + gains.Kd[j] * (z - 1) / (h * z)
        color = f"C{j}"
        for resp, style, label in (((c_s * plant)(1j * w), "-", f"joint {loop.joint}"),
                                   ((c_z * ct.sample_system(plant, h, method="zoh"))(np.exp(1j * w * h)), "--",
                                    f"joint {loop.joint}, sampled h = {h * 1e3:g} ms")):
            ax_m.semilogx(w, 20 * np.log10(np.abs(resp)), style, lw=1.0, color=color, label=label)
            ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(resp))), style, lw=1.0, color=color)
    ax_m.axhline(0, color="k", lw=0.5)
    ax_p.axhline(-180, color="k", lw=0.5)
    ax_m.set(ylabel="|L| [dB]", title="Open joint loops L = C P (linearised at the start pose)")
    ax_p.set(xlabel="omega [rad/s]", ylabel="phase [deg]")
    ax_m.legend(fontsize=7, ncol=2)
    return _save(fig, out_path)
