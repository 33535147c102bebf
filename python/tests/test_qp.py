"""`tremor_mpc.solve_qp` against `tremor-mpc qp solve` on QPs the MPC dumped."""

import json

import pytest
import tremor_mpc
from conftest import same_json

SCENARIO = """
name = "py-qps"
model = "forearm"
duration = 0.02
settle = 0.0
seed = 3
controllers = ["mpc"]

[reference]
kind = "hold"
pose = [0.2, -0.4]

[tremor]
kind = "parkinsonian"
amplitude = 0.5
"""


@pytest.fixture(scope="module")
def qp_files(cli, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("qps")
    (tmp / "s.toml").write_text(SCENARIO)
    cli("run", tmp / "s.toml", "--out", tmp / "out", "--dump-qp", tmp / "qps")
    files = sorted((tmp / "qps").glob("step_*.json"))
    assert len(files) == 10
    return files[::3]


def _no_time(sol):
    return {k: v for k, v in sol.items() if k != "solve_time_us"}


@pytest.mark.parametrize("solver", ["active-set", "riccati", "clarabel"])
def test_solution_equals_qp_solve(cli, qp_files, solver):
    for path in qp_files:
        expected = json.loads(cli("qp", "solve", path, "--solver", solver).stdout)
        qp = json.loads(path.read_text())
        got = tremor_mpc.solve_qp(qp, solver=solver)
        assert got["status"] == "solved"
        same_json(_no_time(got), _no_time(expected))
        # The JSON text and the path give the same solution.
        same_json(_no_time(tremor_mpc.solve_qp(path.read_text(), solver=solver)), _no_time(got))
        same_json(_no_time(tremor_mpc.solve_qp(path, solver=solver)), _no_time(got))


def test_polish_and_tolerance_are_passed_on(cli, qp_files):
    path = qp_files[0]
    args = ("qp", "solve", path, "--solver", "riccati", "--tolerance", "1e-6", "--polish")
    expected = json.loads(cli(*args).stdout)
    got = tremor_mpc.solve_qp(path, solver="riccati", tolerance=1e-6, polish=True)
    same_json(_no_time(got), _no_time(expected))


def test_bad_qps_raise_value_error(cli, qp_files, tmp_path):
    qp = json.loads(qp_files[0].read_text())
    with pytest.raises(ValueError, match="unknown solver 'osqp'"):
        tremor_mpc.solve_qp(qp, solver="osqp")
    with pytest.raises(ValueError, match="tolerance"):
        tremor_mpc.solve_qp(qp, tolerance=-1.0)
    with pytest.raises(ValueError, match="not JSON"):
        tremor_mpc.solve_qp("{ not json")
    broken = dict(qp, format="ocp-qp-json/0")
    path = tmp_path / "broken.json"
    path.write_text(json.dumps(broken))
    proc = cli("qp", "solve", path, check=False)
    with pytest.raises(ValueError) as err:
        tremor_mpc.solve_qp(broken)
    assert proc.returncode != 0 and str(err.value) in proc.stderr
    with pytest.raises(ValueError, match="finite"):
        tremor_mpc.solve_qp(dict(qp, N=float("nan")))
