"""workflows.history: the study times of an earlier warm reproduce, and the order
(workflows.beyond.run_orders) they give the two processes."""

from __future__ import annotations

import json

import pytest

from cdpr_tmd.config import load_config
from cdpr_tmd.workflows import beyond, history


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.delenv("CDPR_TMD_STUDY_TIMES", raising=False)  # (conftest's)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    return tmp_path / "cdpr_tmd" / "study_times.json"


def test_times_are_recorded_and_read_back_under_their_key(cache):
    assert history.history_file() == cache
    assert history.load_times("k") is None  # no file
    history.record_times("k", {"tmds": 8.5, "loads": 2})
    assert history.load_times("k") == {"tmds": 8.5, "loads": 2.0}
    assert history.load_times("other") is None
    history.record_times("k", {"tmds": 7.0})  # replaced, not merged
    assert history.load_times("k") == {"tmds": 7.0}


@pytest.mark.parametrize(
    "text",
    ["not json", "[1, 2]", '{"k": 3}', '{"k": {"times": {"tmds": "fast"}}}',
     '{"k": {"times": {"tmds": -1.0}}}', '{"k": {"times": {"tmds": NaN}}}',
     '{"k": {"times": {"tmds": true}}}', '{"k": {"n": "x", "times": [1]}}',
     '{"k": {"times": {"tmds": 1' + "0" * 400 + "}}}",  # no float holds it
     "[" * 100000 + "]" * 100000],  # deeper than json's recursion
)  # fmt: skip
def test_a_file_not_of_the_form_is_ignored_and_then_replaced(cache, text):
    cache.parent.mkdir(parents=True)
    cache.write_text(text)
    assert history.load_times("k") is None
    history.record_times("j", {"tmds": 1.0})
    assert history.load_times("j") == {"tmds": 1.0}


def test_bad_times_are_not_recorded(cache):
    history.record_times("k", {"tmds": float("nan")})
    history.record_times("k", {})
    assert not cache.exists()


def test_only_the_newest_entries_are_kept(cache):
    for i in range(history.MAX_ENTRIES + 3):
        history.record_times(f"k{i}", {"tmds": float(i)})
    data = json.loads(cache.read_text())
    assert len(data) == history.MAX_ENTRIES
    assert history.load_times("k0") is None and history.load_times("k2") is None
    last = history.MAX_ENTRIES + 2
    assert history.load_times(f"k{last}") == {"tmds": float(last)}
    history.record_times("k3", {"tmds": 0.5})  # the oldest kept, made the newest
    history.record_times("new", {"tmds": 0.5})
    assert history.load_times("k3") == {"tmds": 0.5} and history.load_times("k4") is None


def test_cdpr_tmd_study_times_names_the_file(tmp_path, monkeypatch):
    monkeypatch.setenv("CDPR_TMD_STUDY_TIMES", str(tmp_path / "t.json"))
    assert history.history_file() == tmp_path / "t.json"


def test_an_unwritable_cache_is_ignored(tmp_path, monkeypatch):
    monkeypatch.delenv("CDPR_TMD_STUDY_TIMES", raising=False)
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))  # a file, not a folder
    history.record_times("k", {"tmds": 1.0})
    assert history.load_times("k") is None


def test_the_key_changes_with_the_configuration_and_the_numba_cache(monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    a = history.history_key("abc")
    assert a == history.history_key("abc")
    assert a != history.history_key("abd")
    monkeypatch.setenv("NUMBA_CACHE_DIR", "/tmp/an-empty-numba-cache")  # a cold start
    assert history.history_key("abc") != a


def test_with_every_studys_time_both_take_them_longest_first():
    cfg = load_config(None)
    names = beyond.beyond_names(cfg)
    times = {n: float(len(n)) for n in names}  # ties: name order
    main_order, partner_order = beyond.run_orders(cfg, times)
    assert main_order == partner_order
    got = [n for token in main_order for n in beyond.units(token)]
    assert sorted(got) == sorted(names)  # each study once
    # adaptive follows tmds (it repeats their simulations): one entry of their time
    assert "tmds+adaptive" in main_order and "adaptive" not in main_order
    cost = {t: sum(times[n] for n in beyond.units(t)) for t in main_order}
    assert [cost[t] for t in main_order] == sorted(cost.values(), reverse=True)
    solo = [t for t in main_order if "+" not in t]
    assert solo == sorted(solo, key=lambda n: (-times[n], n))


def test_a_follower_without_its_study_is_an_entry_of_its_own():
    names = tuple(n for n in beyond.beyond_names(load_config(None)) if n != "tmds")
    order = beyond._orders(names, {n: 1.0 for n in names})[0]
    assert "adaptive" in order and not any("+" in t for t in order)


def test_a_chain_of_follows_falls_back_to_the_kernel_order(monkeypatch):
    import dataclasses

    cfg = load_config(None)
    names = beyond.beyond_names(cfg)
    declared = dict(beyond.beyond())
    declared["tmds"] = dataclasses.replace(declared["tmds"], follows="loads")  # a chain
    monkeypatch.setattr(beyond, "beyond", lambda: declared)
    order = beyond._orders(names, {n: 1.0 for n in names})
    assert order == beyond._orders(names, None)  # every study still runs once


def test_no_study_follows_one_that_follows_another_or_is_not_declared():
    from cdpr_tmd.catalog import studies

    declared = studies()
    for name, s in declared.items():
        if s.follows:
            assert s.follows in declared, name
            assert not declared[s.follows].follows, (name, s.follows)


def test_without_every_studys_time_the_kernel_order_is_kept():
    cfg = load_config(None)
    names = beyond.beyond_names(cfg)
    cold = beyond.run_orders(cfg)
    assert not any("+" in t for t in cold[0] + cold[1])
    assert beyond.run_orders(cfg, None) == cold
    assert beyond.run_orders(cfg, {n: 1.0 for n in names[1:]}) == cold
    extra = beyond.run_orders(cfg, {n: 1.0 for n in names} | {"unknown": 9.0})[0]
    assert sorted(n for t in extra for n in beyond.units(t)) == sorted(names)
