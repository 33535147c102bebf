"""tremor-mpc from Python: a notebook-style tour, runnable as a script.

    python python/examples/quickstart.py [--out DIR]

1. Runs the paper's scenario (`tawe-tremor`: passive, PD + gravity feed-forward and MPC on the
   forearm + TAWE model under a Parkinsonian tremor torque) and prints its summary.
2. Plots the wrist angles and the PSD of the tracking error (matplotlib, if installed).
3. Steps the MPC by hand: an explicit Euler loop of the forearm model holding a pose under a
   5 Hz tremor, the controller called in its two phases (prepare, then feedback).
"""

import argparse
from pathlib import Path

import numpy as np
import tremor_mpc

# %% 1. The paper's scenario
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", type=Path, default=Path("results/python-quickstart"))
args = parser.parse_args()

result = tremor_mpc.run("tawe-tremor")
summary, traces = result["summary"], result["trace"]
print(f"scenario {summary['scenario']}")
print(f"{'controller':<10} {'rms err RUD/FE (rad)':>22} {'band reduction RUD/FE':>24}")
for key, c in summary["controllers"].items():
    red = c["tremor_band_power_reduction"]
    red = "-" if red is None else f"{100 * red[0]:.1f}% / {100 * red[1]:.1f}%"
    print(f"{key:<10} {c['rms_error_rad'][0]:>10.4f} / {c['rms_error_rad'][1]:<9.4f} {red:>24}")

# %% 2. Angles and the error PSD (one array per signal: trace["x"] is (T, 4))
def psd(e, dt, segment=512):
    """Welch's PSD of a signal sampled every dt seconds (Hann window, half overlap)."""
    win = np.hanning(segment)
    step = segment // 2
    frames = [e[i:i + segment] for i in range(0, len(e) - segment + 1, step)]
    spectra = [np.abs(np.fft.rfft(win * (f - f.mean()))) ** 2 for f in frames]
    scale = 2.0 * dt / np.sum(win ** 2)
    return np.fft.rfftfreq(segment, dt), scale * np.mean(spectra, axis=0)

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    plt = None
    print("matplotlib is not installed: no figures (pip install matplotlib)")

if plt is not None:
    args.out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(3, 1, figsize=(8, 9))
    for key, tr in traces.items():
        axes[0].plot(tr["t"], tr["x"][:, 0], label=key)
        axes[1].plot(tr["t"], tr["x"][:, 1], label=key)
        f, p = psd(tr["x"][:, 1] - tr["x_ref"][:, 1], tr["t"][1] - tr["t"][0])
        axes[2].semilogy(f, p, label=key)
    axes[0].plot(tr["t"], tr["x_ref"][:, 0], "k--", label="reference")
    axes[1].plot(tr["t"], tr["x_ref"][:, 1], "k--", label="reference")
    axes[0].set_ylabel("RUD (rad)")
    axes[1].set_ylabel("FE (rad)")
    axes[1].set_xlabel("t (s)")
    axes[2].axvspan(3.0, 6.0, color="0.9", label="tremor band")
    axes[2].set_xlim(0, 20)
    axes[2].set_xlabel("frequency (Hz)")
    axes[2].set_ylabel("FE error PSD (rad^2/Hz)")
    for ax in axes:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / "quickstart.png", dpi=120)
    print(f"wrote {args.out / 'quickstart.png'}")

# %% 3. The MPC stepped by hand on the forearm model
model = tremor_mpc.Model("forearm")
mpc = tremor_mpc.Mpc(model, horizon=20, dt=0.002)
pose = np.array([-0.1, 0.3, 0.0, 0.0])  # RUD, FE (rad), rates (rad/s)
x = pose.copy()
errors = []
for k in range(1000):
    t = k * mpc.dt
    h = np.array([0.3 * np.sin(2 * np.pi * 5 * t), 0.5 * np.sin(2 * np.pi * 5 * t + 1)])
    mpc.prepare(x, pose)  # before the measurement: linearise when due, write the QP
    u = mpc.feedback(x)  # when it arrives: solve, the torque to apply (N m)
    qdd = model.eval(x, u, h)["qdd"]  # the wrist's response (your simulator or device here)
    x = x + mpc.dt * np.concatenate([x[2:], qdd])
    errors.append(x[:2] - pose[:2])
stats = mpc.stats()
rms = np.sqrt(np.mean(np.array(errors[250:]) ** 2, axis=0))
print(f"hand-stepped MPC: rms error RUD {rms[0]:.4f}, FE {rms[1]:.4f} rad; "
      f"{stats['steps']} steps, {stats['qp_failures']} QP failures, "
      f"feedback median {stats['feedback_time_us']['median']:.1f} us")
