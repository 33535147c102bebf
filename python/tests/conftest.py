"""Shared fixtures: the CLI binary (to compare against) and a short scenario file."""

import json
import math
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# Keys of summary.json that are wall-clock measurements, not results.
TIMING_KEYS = {"solve_time_us", "prepare_time_us", "feedback_time_us", "realtime_factor"}

SHORT_SCENARIO = """
name = "py-short"
model = "tawe"
duration = 1.3
settle = 0.2
seed = 7
controllers = ["passive", "pd", "mpc"]

[reference]
kind = "hold"
pose = [-0.1, 0.3]

[tremor]
kind = "parkinsonian"
amplitude = 0.1
"""


def _cli_command():
    exe = os.environ.get("TREMOR_MPC_CLI")
    if exe:
        return [exe]
    return ["cargo", "run", "--release", "--quiet", "--manifest-path", str(ROOT / "Cargo.toml"),
            "--bin", "tremor-mpc", "--"]


@pytest.fixture(scope="session")
def cli():
    """Runs `tremor-mpc ARGS...` and returns the completed process (stdout, stderr, returncode).

    The binary is $TREMOR_MPC_CLI, else `cargo run --release` in the workspace."""
    base = _cli_command()

    def run(*args, check=True):
        proc = subprocess.run(base + [str(a) for a in args], capture_output=True, text=True)
        if check and proc.returncode != 0:
            raise AssertionError(f"tremor-mpc {' '.join(map(str, args))} failed:\n{proc.stderr}")
        return proc

    return run


@pytest.fixture
def short_scenario(tmp_path):
    """A 1.3 s scenario file of the TAWE model under tremor (passive, pd, mpc)."""
    path = tmp_path / "short.toml"
    path.write_text(SHORT_SCENARIO)
    return path


def strip_timing(value):
    """`value` without the wall-clock keys, recursively."""
    if isinstance(value, dict):
        return {k: strip_timing(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [strip_timing(v) for v in value]
    return value


def same_json(a, b, path="$"):
    """Asserts that two JSON-like values are equal, numbers bit for bit (NaN equals NaN)."""
    if isinstance(a, dict) and isinstance(b, dict):
        assert a.keys() == b.keys(), f"{path}: keys {sorted(a)} != {sorted(b)}"
        for k in a:
            same_json(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list) and isinstance(b, list):
        assert len(a) == len(b), f"{path}: lengths {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            same_json(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        pass
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


def load_json(text):
    return json.loads(text)
