"""The OMPL benchmark (``python -m sim.bench.ompl``): each measured check does what its name says
and keeps the planner contract; a tiny run writes both tables; bad usage exits 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("ompl")

from bezier.paper import ARM, GOAL, PARK
from elastic.geometry.clearance import ClearanceKernel
from elastic.planners.certify import certify_path
from elastic.planners.ompl_check import ScalarClearance
from sim.bench.ompl import CHECKS, planner_with_check
from sim.bench.ompl.__main__ import main
from tests.oracle import path_collides
from tests.test_ompl_planner import BLOCKING


def _spy(monkeypatch: pytest.MonkeyPatch, cls: type, name: str) -> list:
    calls: list = []
    real = getattr(cls, name)

    def spy(self, *args, **kwargs):
        calls.append(args)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(cls, name, spy)
    return calls


@pytest.mark.parametrize("check", CHECKS)
def test_each_check_keeps_the_contract_and_uses_what_it_names(monkeypatch, check):
    kernel = _spy(monkeypatch, ClearanceKernel, "clearance")
    certify = _spy(monkeypatch, ScalarClearance, "certify")
    traj = planner_with_check(check, ARM, 3.0, seed=2, time_limit=2.0).plan(PARK, GOAL, BLOCKING)
    q = traj.configs
    np.testing.assert_array_equal(q[[0, -1]], [PARK, GOAL])
    assert certify_path(ARM, BLOCKING, q).ok and not path_collides(ARM, BLOCKING, q)
    single = sum(np.shape(args[0]) == (ARM.n,) for args in kernel)
    batches = sum(np.ndim(args[0]) == 2 and len(args[0]) > 2 for args in kernel)
    assert (single > 50) == (check == "kernel")  # one kernel call per state
    assert (batches > 20) == (check in ("batched", "certify"))  # one or more per motion
    assert (len(certify) > 20) == (check == "certified")  # the scalar certificate


def test_tiny_run_writes_both_tables(tmp_path, capsys):
    argv = ["--repeats", "1", "--blocked", "1", "--resolution", "5", "--out-dir"]
    assert main([*argv, str(tmp_path)]) == 0
    res = json.loads((tmp_path / "bench-ompl.json").read_text())
    assert res["scenes"] == ["1a", "1b", "2a", "2b", "b0"]
    methods = {"bezier", *(f"check:{c}" for c in CHECKS), *(k for _, _, k in res["planner_rows"])}
    assert set(res["cells"]) == methods
    for cells in res["cells"].values():
        for cell in cells.values():
            assert cell["runs"] == 1 and cell["cpu_s"][0] > 0
            assert len(cell["errors"]) == cell["runs"] - cell["successes"]
    # The default check and the planners with it solve these scenes (the grid planner could).
    assert all(c["successes"] == 1 for c in res["cells"]["check:certified"].values())
    md = (tmp_path / "bench-ompl.md").read_text()
    assert "## Validity checks" in md and "## Planners" in md and "BITstar + simplify" in md
    assert "## Planners" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv", [["--repeats", "0"], ["--time-limit", "-1"], ["--resolution", "0.1"]]
)
def test_bad_usage_exits_2_with_one_line(tmp_path, capsys, argv):
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--blocked", "0", "--out-dir", str(tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err and "Traceback" not in "".join(err)
    assert not list(tmp_path.iterdir())
