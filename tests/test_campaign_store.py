"""The campaign's JSON-lines store and its keys: what is kept, what a crash can tear, what a
resume refuses (sim/bench/campaign/store.py, fingerprint.py)."""

from __future__ import annotations

import json
import os
from dataclasses import replace
from pathlib import Path

import pytest

from sim.bench.campaign.fingerprint import (
    campaign_identity,
    code_version,
    episode_key,
    identity_difference,
)
from sim.bench.campaign.jobs import Job
from sim.bench.campaign.store import (
    EpisodeStore,
    StoreError,
    StoreLockedError,
    StoreMismatchError,
)
from sim.episode import EpisodeConfig

META = {"episodes": 2, "seed": 0, "strategies": ["elastic"], "executor": "serial", "workers": 1}


def _identity(**meta: object) -> dict:
    return campaign_identity(META | meta, ["k0", "k1", "k2"])


def _rec(i: int, **extra: object) -> dict:
    return {"index": i, "strategy": "elastic", "success": True, "x": [0.1 * i, 1e-17], **extra}


def _filled(tmp_path: Path, n: int = 3) -> Path:
    with EpisodeStore.open(tmp_path / "s.jsonl", _identity(), resume=False) as store:
        for i in range(n):
            store.append([(f"k{i}", _rec(i))])
    return tmp_path / "s.jsonl"


def test_records_come_back_as_written_and_in_key_order(tmp_path: Path) -> None:
    path = _filled(tmp_path)
    lines = path.read_text().splitlines()
    assert len(lines) == 4 and json.loads(lines[0])["identity"] == _identity()
    with EpisodeStore.open(path, _identity(), resume=True) as store:
        assert not store.torn
        assert store.records(["k2", "k0", "k1"]) == [_rec(2), _rec(0), _rec(1)]
        with pytest.raises(KeyError):
            store.records(["k9"])


@pytest.mark.parametrize("cut", [1, 7, "garbage"])
def test_a_torn_last_line_is_cut_off_and_its_episode_is_missing(tmp_path: Path, cut) -> None:
    path = _filled(tmp_path)
    whole = path.read_bytes()
    last = whole.rstrip(b"\n").rsplit(b"\n", 1)[1]
    if cut == "garbage":  # e.g. a power loss: zeros where the line was, newline kept
        torn = whole[: -len(last) - 1] + b"\0" * len(last) + b"\n"
    else:  # a write stopped part way (SIGKILL, full disk)
        torn = whole[: -int(cut)]
    path.write_bytes(torn)
    with EpisodeStore.open(path, _identity(), resume=True) as store:
        assert store.torn
        assert set(store.finished) == {"k0", "k1"}
        store.append([("k2", _rec(2, again=True))])
    data = path.read_bytes()
    assert data.startswith(whole[: -len(last) - 1]) and data.endswith(b"\n")
    assert all(json.loads(line) for line in data.splitlines())  # the torn bytes are gone
    with EpisodeStore.open(path, _identity(), resume=True) as store:
        assert not store.torn
        assert store.records(["k0", "k1", "k2"]) == [_rec(0), _rec(1), _rec(2, again=True)]


def test_a_damaged_line_before_the_last_is_refused(tmp_path: Path) -> None:
    path = _filled(tmp_path)
    lines = path.read_bytes().split(b"\n")
    lines[2] = lines[2][:10]
    path.write_bytes(b"\n".join(lines))
    with pytest.raises(StoreError, match="line 3 of 4 is damaged"):
        EpisodeStore.open(path, _identity(), resume=True)


def test_a_resume_of_another_campaign_is_refused_and_says_what_differs(tmp_path: Path) -> None:
    path = _filled(tmp_path)
    before = path.read_bytes()
    with pytest.raises(StoreMismatchError, match=r"episodes 2 -> 3"):
        EpisodeStore.open(path, _identity(episodes=3), resume=True)
    assert path.read_bytes() == before  # refused: nothing touched
    # Where it ran is not what it computed: another executor resumes the same campaign.
    with EpisodeStore.open(path, _identity(executor="dask", workers=8), resume=True) as store:
        assert len(store.finished) == 3
    other_code = _identity() | {"code": "0" * 64}
    assert identity_difference(_identity(), other_code).startswith("code version")


def test_without_resume_the_file_starts_over(tmp_path: Path) -> None:
    path = _filled(tmp_path)
    with EpisodeStore.open(path, _identity(episodes=3), resume=False) as store:
        assert not store.finished
    assert len(path.read_text().splitlines()) == 1


def test_a_store_in_use_is_refused(tmp_path: Path) -> None:
    path = _filled(tmp_path)
    with EpisodeStore.open(path, _identity(), resume=True):
        with pytest.raises(StoreLockedError, match="another campaign"):
            EpisodeStore.open(path, _identity(), resume=True)
        with pytest.raises(StoreLockedError):
            EpisodeStore.open(path, _identity(), resume=False)
    EpisodeStore.open(path, _identity(), resume=True).close()  # unlocked on close


def test_an_error_record_is_not_a_finished_episode(tmp_path: Path) -> None:
    err = {"index": 1, "strategy": "elastic", "error": "KilledWorker: ...", "attempts": 2}
    path = tmp_path / "s.jsonl"
    with EpisodeStore.open(path, _identity(), resume=False) as store:
        store.append([("k0", _rec(0)), ("k1", err)])
    with EpisodeStore.open(path, _identity(), resume=True) as store:
        assert set(store.finished) == {"k0"} and store.records(["k1"]) == [err]
        store.append([("k1", _rec(1))])  # the resume ran it again
        store.append([("k1", err)])  # a later error never replaces a result
    with EpisodeStore.open(path, _identity(), resume=True) as store:
        assert store.records(["k0", "k1"]) == [_rec(0), _rec(1)] and not store.errors


def test_every_append_is_on_disk_before_it_returns(tmp_path: Path) -> None:
    path = tmp_path / "s.jsonl"
    with EpisodeStore.open(path, _identity(), resume=False) as store:
        store.append([("k0", _rec(0)), ("k1", _rec(1))])
        # Another reader (a new open file description) sees both lines whole.
        fd = os.open(path, os.O_RDONLY)
        try:
            text = os.read(fd, 1 << 20).decode()
        finally:
            os.close(fd)
        assert text.endswith("\n") and len(text.splitlines()) == 3


def test_episode_key_is_what_determines_the_episode() -> None:
    cfg = EpisodeConfig(mode="moving", n_obstacles=2, speed=1.5, seed=3, duration=4.0, legs=2)
    key = episode_key(Job(0, "elastic", cfg))
    assert episode_key(Job(17, "elastic", cfg)) == key  # the index only orders results
    assert episode_key(Job(0, "open-loop", cfg)) != key
    for change in ({"seed": 4}, {"speed": 1.0}, {"duration": 5.0}, {"rate": 50.0}):
        assert episode_key(Job(0, "elastic", replace(cfg, **change))) != key, change


def test_identity_holds_the_code_version_and_not_where_it_ran() -> None:
    ident = _identity()
    assert ident["code"] == code_version() and len(ident["code"]) == 64
    assert "executor" not in ident["meta"] and "workers" not in ident["meta"]
    assert campaign_identity(META, ["k0", "k2", "k1"]) != ident  # the episodes, in order
