"""The cost of stepping the MPC from Python: `Mpc.feedback` timed from Python against the Rust
feedback step it wraps (timed inside the extension, `stats()["feedback_time_us"]`).

    python python/examples/bench_feedback.py [--calls 10000]

The controller is prepared once and fed back the same state every call, so every feedback is
the same warm-started QP solve and the difference of the medians is the Python call's cost
(argument conversion, the returned array, the interpreter).
"""

import argparse
import time

import numpy as np
import tremor_mpc

parser = argparse.ArgumentParser()
parser.add_argument("--calls", type=int, default=10_000)
calls = parser.parse_args().calls

pose = np.array([-0.1, 0.3, 0.0, 0.0])
mpc = tremor_mpc.Mpc("forearm")
mpc.prepare(pose, pose)
for _ in range(100):  # warm up: caches, the working set
    mpc.feedback(pose)
skip = mpc.stats()["steps"]

per_call = np.empty(calls)
clock = time.perf_counter
for i in range(calls):
    t0 = clock()
    mpc.feedback(pose)
    per_call[i] = clock() - t0
timer = np.median([clock() - clock() for _ in range(1000)])  # the clock's own cost (negative)

rust = np.asarray(mpc.stats()["solve_times_us"])[skip:]  # the QP solves of the timed calls
rust_feedback = mpc.stats()["feedback_time_us"]
python_us = np.median(per_call) * 1e6 + timer * 1e6
print(f"{calls} calls of Mpc.feedback from Python: median {python_us:.2f} us "
      f"(p99 {np.percentile(per_call, 99) * 1e6:.2f} us)")
print(f"Rust feedback step (inside the extension): median {rust_feedback['median']:.2f} us, "
      f"of which the QP solve {np.median(rust):.2f} us")
print(f"overhead of the Python call: {python_us - rust_feedback['median']:.2f} us")
