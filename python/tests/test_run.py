"""`tremor_mpc.run` against `tremor-mpc run`: the same summary and traces for the same file."""

import csv
import json

import numpy as np
import pytest
import tremor_mpc
from conftest import SHORT_SCENARIO, same_json, strip_timing


def test_summary_and_trace_equal_the_cli(cli, short_scenario, tmp_path):
    out = tmp_path / "out"
    cli("run", short_scenario, "--out", out)
    expected = json.loads((out / "summary.json").read_text())
    result = tremor_mpc.run(str(short_scenario))
    same_json(strip_timing(result["summary"]), strip_timing(expected))
    assert result["summary"]["controllers"]["mpc"]["tremor_band_power_reduction"][1] > 0.5

    with open(out / "trace.csv") as f:
        rows = list(csv.DictReader(f))
    for key, trace in result["trace"].items():
        mine = [r for r in rows if r["controller"] == key]
        assert len(mine) == len(trace["t"]) > 0
        col = lambda *names: np.array([[float(r[n]) for n in names] for r in mine])
        # trace.csv prints shortest round-trip decimals: equal bit for bit.
        np.testing.assert_array_equal(trace["t"], col("t")[:, 0])
        np.testing.assert_array_equal(trace["x"], col("rud", "fe", "drud", "dfe"))
        np.testing.assert_array_equal(trace["x_ref"], col("rud_ref", "fe_ref", "drud_ref", "dfe_ref"))
        np.testing.assert_array_equal(trace["u"], col("u1", "u2"))
        np.testing.assert_array_equal(trace["tau"], col("tau_rud", "tau_fe"))
        np.testing.assert_array_equal(trace["h"], col("h_rud", "h_fe"))


def test_traces_are_one_array_per_signal():
    result = tremor_mpc.run(SHORT_SCENARIO, controllers=["passive"])
    assert list(result["trace"]) == ["passive"]
    assert list(result["summary"]["controllers"]) == ["passive"]
    tr = result["trace"]["passive"]
    steps = 650  # 1.3 s at 2 ms
    shapes = {"t": (steps,), "x": (steps, 4), "x_ref": (steps, 4), "u": (steps, 2),
              "tau": (steps, 2), "h": (steps, 2)}
    for name, shape in shapes.items():
        a = tr[name]
        assert isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == shape, name
        assert a.flags["C_CONTIGUOUS"], name
    np.testing.assert_allclose(np.diff(tr["t"]), 0.002)
    # Passive holds the reference pose against gravity only: the tremor moves the wrist.
    assert np.ptp(tr["x"][:, 1]) > 1e-3


def test_a_builtin_runs_by_name():
    names = tremor_mpc.run("tawe-tremor", controllers=["passive"])["summary"]
    assert names["scenario"] == "tawe-tremor"


@pytest.mark.parametrize(
    "scenario, controllers, message",
    [
        ("no-such-scenario", None, "is neither a built-in scenario"),
        (SHORT_SCENARIO.replace("duration = 1.3", "duration = -1.0"), None,
         "`duration` = -1 is outside the allowed range"),
        (SHORT_SCENARIO + "\nbogus = 1\n", None, "unknown field `bogus`"),
        (SHORT_SCENARIO, ["mpc", "lqr"], "unknown variant `lqr`"),
        (SHORT_SCENARIO, ["mpc", "mpc"], "names `mpc` twice"),
    ],
)
def test_bad_input_raises_value_error(scenario, controllers, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("(", r"\(")):
        tremor_mpc.run(scenario, controllers=controllers)


def test_bad_file_gives_the_cli_message(cli, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(SHORT_SCENARIO.replace("amplitude = 0.1", "amplitude = 9.0"))
    proc = cli("run", path, "--out", tmp_path / "out", check=False)
    assert proc.returncode != 0
    with pytest.raises(ValueError) as err:
        tremor_mpc.run(path)
    assert str(err.value) in proc.stderr


def test_overrides_equal_the_cli_flags(cli, short_scenario, tmp_path):
    out = tmp_path / "out"
    flags = ["--set", "tremor.amplitude=0.2", "--set", "mpc.horizon=10", "--seed", "11",
             "--duration", "1.25"]
    cli("run", short_scenario, "--out", out, *flags)
    expected = json.loads((out / "summary.json").read_text())
    result = tremor_mpc.run(short_scenario, set=["tremor.amplitude=0.2", "mpc.horizon=10"],
                            seed=11, duration=1.25)
    same_json(strip_timing(result["summary"]), strip_timing(expected))
    assert result["summary"]["seed"] == 11 and len(result["trace"]["mpc"]["t"]) == 625
    with pytest.raises(ValueError, match="tremor.amplitud"):
        tremor_mpc.run(short_scenario, set=["tremor.amplitud=0.2"])
