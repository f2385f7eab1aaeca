"""Running ``python -m sim.bench`` persisted and resumable (sim/bench/campaign/execution.py):
SIGKILL or Ctrl-C, then ``--resume``, gives the report of an uninterrupted run; a torn last line
is redone; a resume with other arguments or code is refused; the progress line."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from sim.bench.__main__ import main
from sim.bench.campaign import CampaignProgress, strip_wall
from sim.bench.campaign.execution import HOLD_ENV
from sim.bench.campaign.schema import episode_row
from sim.bench.campaign.store import STORE_NAME

# 10 short episodes of the cheap strategies, serial: about 0.1 s each.
TINY = [
    "--strategies",
    "open-loop,elastic",
    "--modes",
    "moving",
    "--counts",
    "2",
    "--speeds",
    "1.5",
    "--episodes",
    "5",
    "--duration",
    "3",
    "--no-plots",
    "--latency",
    "none",  # deterministic: the results do not depend on the machine's speed
    "--executor",
    "serial",
]
ROOT = Path(__file__).resolve().parent.parent


def _run(out: Path, *extra: str) -> dict:
    with open(out / "stdout.txt", "w") as stream:
        assert main([*TINY, "--out-dir", str(out), *extra], stream=stream) == 0
    return json.loads((out / "bench-campaign.json").read_text())


def _comparable(doc: dict) -> dict:
    doc = strip_wall(doc)
    for key in ("executor", "workers", "dask"):
        doc["meta"].pop(key, None)
    return doc


def _records(out: Path) -> int:
    path = out / STORE_NAME
    return len(path.read_text().splitlines()) - 1 if path.exists() else 0


@pytest.fixture(scope="module")
def whole(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """An uninterrupted run: its directory and its report."""
    out = tmp_path_factory.mktemp("whole")
    return out, _comparable(_run(out))


@pytest.fixture
def uninterrupted(whole: tuple[Path, dict]) -> dict:
    return whole[1]


def _assert_stored_as_uninterrupted(out: Path, uninterrupted: dict) -> None:
    """Each stored episode is the uninterrupted run's (none was stopped part way); the last line
    may be torn (a SIGKILL during its write), and the resume cuts it off."""
    whole = {(e["strategy"], e["seed"]): e for e in uninterrupted["episodes"]}
    lines = (out / STORE_NAME).read_bytes().split(b"\n")[1:]
    if lines and lines[-1] == b"":
        lines.pop()
    for i, line in enumerate(lines):
        try:
            rec = strip_wall(episode_row(json.loads(line)["record"]))
        except ValueError:
            assert i == len(lines) - 1, f"line {i + 2} is damaged"
            continue
        assert rec == whole[rec["strategy"], rec["seed"]]


HANG_GUARD = 600.0
"""Seconds a test waits for the campaign before it calls it hung (imports and the first
kernel compilation come first: minutes on a loaded machine with a cold cache)."""


def _interrupted(out: Path, sig: int) -> subprocess.CompletedProcess:
    """Start the campaign in a subprocess and send it ``sig`` once 2 episodes are stored; the
    campaign holds still there (``HOLD_ENV``), so the signal lands mid-campaign however fast the
    episodes run and however long this process is kept off the CPU."""
    cmd = [sys.executable, "-m", "sim.bench", *TINY, "--out-dir", str(out)]
    env = {**os.environ, HOLD_ENV: "2"}
    proc = subprocess.Popen(
        cmd,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # SIGINT at its default: a child of a background job would inherit it ignored
    deadline = time.monotonic() + HANG_GUARD
    while _records(out) < 2 and proc.poll() is None:
        if time.monotonic() > deadline:  # a hang: never signal before 2 episodes are stored
            proc.kill()
            pytest.fail(f"fewer than 2 episodes stored in {HANG_GUARD:g} s")
        time.sleep(0.01)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=HANG_GUARD)
    return subprocess.CompletedProcess(cmd, proc.returncode, stdout, stderr)


def test_sigkill_then_resume_gives_the_uninterrupted_report(
    tmp_path: Path, uninterrupted: dict
) -> None:
    done = _interrupted(tmp_path, signal.SIGKILL)
    assert done.returncode == -signal.SIGKILL, done.stderr
    kept = _records(tmp_path)
    assert kept == 2  # killed mid-campaign (held after 2), the finished episodes kept
    _assert_stored_as_uninterrupted(tmp_path, uninterrupted)
    assert not (tmp_path / "bench-campaign.json").exists()
    assert _comparable(_run(tmp_path, "--resume")) == uninterrupted
    assert _records(tmp_path) == 10  # only the missing episodes ran


def test_ctrl_c_exits_130_keeps_the_finished_episodes_and_resumes(
    tmp_path: Path, uninterrupted: dict
) -> None:
    done = _interrupted(tmp_path, signal.SIGINT)
    assert done.returncode == 130, done.stderr
    assert "--resume continues" in done.stderr.splitlines()[-1]
    kept = _records(tmp_path)
    assert kept == 2  # held after 2 episodes: the signal landed mid-campaign
    _assert_stored_as_uninterrupted(tmp_path, uninterrupted)
    assert _comparable(_run(tmp_path, "--resume")) == uninterrupted


def test_a_torn_last_line_is_redone(
    tmp_path: Path, whole: tuple[Path, dict], capsys: pytest.CaptureFixture[str]
) -> None:
    uninterrupted = whole[1]
    path = tmp_path / STORE_NAME
    data = (whole[0] / STORE_NAME).read_bytes()
    path.write_bytes(data[: -len(data.rstrip(b"\n").rsplit(b"\n", 1)[1]) // 2])
    capsys.readouterr()
    assert _comparable(_run(tmp_path, "--resume")) == uninterrupted
    assert "torn last line cut off" in capsys.readouterr().err
    assert _records(tmp_path) == 10
    assert all(json.loads(x) for x in path.read_text().splitlines())


def test_a_resume_with_other_arguments_or_code_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    small = [*TINY[:9], "2", *TINY[10:]]  # --episodes 2
    assert main([*small, "--out-dir", str(tmp_path)], stream=io.StringIO()) == 0
    before = (tmp_path / STORE_NAME).read_bytes()
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main([*small, "--seed", "5", "--out-dir", str(tmp_path), "--resume"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "seed 0 -> 5" in err[0] and "without --resume" in err[0], err

    import sim.bench.campaign.fingerprint as fingerprint

    monkeypatch.setattr(fingerprint, "code_version", lambda: "f" * 64)
    with pytest.raises(SystemExit) as exc:
        main([*small, "--out-dir", str(tmp_path), "--resume"])
    assert exc.value.code == 2 and "code version" in capsys.readouterr().err
    assert (tmp_path / STORE_NAME).read_bytes() == before


def test_progress_line_counts_done_rate_eta_errors_and_retries() -> None:
    out = io.StringIO()
    bar = CampaignProgress(4, stream=out, done=1, dashboard="http://107.0.0.1:8787/status")
    rec = {"strategy": "elastic", "mode": "moving", "count": 2, "speed": 1.5, "seed": 0}
    bar(rec | {"success": False})
    bar.retried(None, RuntimeError("worker died"))
    bar(rec | {"error": "KilledWorker: ...", "attempts": 2})
    first, *lines = out.getvalue().split("\r")
    assert first == "dask dashboard: http://107.0.0.1:8787/status\n"
    assert " 2/4 episodes" in lines[0] and "failed 1" in lines[0] and "errors" not in lines[0]
    assert " 3/4 episodes" in lines[1] and "errors 1  retried 1" in lines[1]
    assert "/s  elapsed" in lines[1] and "eta " in lines[1]
    assert not out.getvalue().endswith("\n")
    bar(rec | {"success": True})
    assert out.getvalue().endswith("\n")


def test_an_episode_stopped_by_ctrl_c_is_no_result(monkeypatch: pytest.MonkeyPatch) -> None:
    """run_job raises KeyboardInterrupt, never returns a record, for an episode that Ctrl-C
    stopped part way (a real SIGINT, sent from inside the 10th control tick)."""
    import sim.bench.campaign.jobs as jobs
    from sim.episode import EpisodeConfig

    real = jobs.make_factory

    class SigintOnTenthStep:  # a test double: the real controller, plus a SIGINT
        def __init__(self, inner: object) -> None:
            self.inner, self.steps = inner, 0

        def step(self, *args: object) -> object:
            self.steps += 1
            if self.steps == 10:
                os.kill(os.getpid(), signal.SIGINT)
            return self.inner.step(*args)  # type: ignore[attr-defined]

        def __getattr__(self, name: str) -> object:
            return getattr(self.inner, name)

    def factory_with_sigint(name: str) -> Callable[..., object]:
        inner = real(name)
        return lambda arm, goal, config: SigintOnTenthStep(inner(arm, goal, config))

    monkeypatch.setattr(jobs, "make_factory", factory_with_sigint)
    cfg = EpisodeConfig(mode="moving", n_obstacles=2, speed=1.5, seed=0, duration=3.0, legs=2)
    with pytest.raises(KeyboardInterrupt, match=r"episode 7 interrupted at t = 0.1 s"):
        jobs.run_job(jobs.Job(7, "elastic", cfg))


def test_dask_without_the_extra_exits_2_saying_what_to_install(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed
    with pytest.raises(SystemExit) as exc:
        main([*TINY, "--out-dir", str(tmp_path), "--dask", "local:1"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith('pip install -e ".[cluster]"'), err
