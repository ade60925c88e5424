"""Disk cache: keyed by every input and the version, atomic, verified on read, overridable location."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

import sim_core
from sim_core.cache import CacheWarning, DiskCache, cache_key, default_cache_dir
from sim_core.track import PanelParameters, RailPad


def test_key_changes_with_every_input_and_the_version(monkeypatch):
    p = PanelParameters()
    k0 = cache_key("modes", p)
    assert cache_key("modes", PanelParameters()) == k0  # deterministic
    changed = dataclasses.replace(p, default_pad=RailPad(100e6 * (1 + 1e-12), 15e3))
    assert cache_key("modes", changed) != k0  # sensitive to the last digit
    assert cache_key("green", p) != k0
    monkeypatch.setattr(sim_core.cache, "__version__", "9.9.9")
    assert cache_key("modes", p) != k0


def test_round_trip_and_atomic_write(tmp_path):
    cache = DiskCache(tmp_path)
    arrays = {"a": np.arange(5.0), "b": np.eye(3) * (1 + 2j)}
    path = cache.store("kind", "k1", arrays)
    got = cache.load("kind", "k1")
    assert set(got) == {"a", "b"} and np.array_equal(got["b"], arrays["b"])
    assert not [f for f in os.listdir(path.parent) if f.startswith(".tmp-")]  # no temporary left behind


def test_corrupt_entry_is_detected_deleted_and_recomputed(tmp_path):
    cache = DiskCache(tmp_path)
    path = cache.store("kind", "k1", {"a": np.arange(1000.0)})
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF  # flip bits inside the payload
    path.write_bytes(bytes(data))
    with pytest.warns(CacheWarning, match="unusable"):
        assert cache.load("kind", "k1") is None
    assert not path.exists()
    calls = []
    out = cache.get_or_compute("kind", {"x": 1}, lambda: calls.append(1) or {"a": np.ones(3)})
    assert calls == [1] and np.array_equal(out["a"], np.ones(3))


def test_stale_entry_under_another_key_is_rejected(tmp_path):
    cache = DiskCache(tmp_path)
    src = cache.store("kind", "k1", {"a": np.arange(3.0)})
    os.replace(src, cache.path("kind", "k2"))  # misplaced/stale file
    with pytest.warns(CacheWarning, match="key mismatch"):
        assert cache.load("kind", "k2") is None


def test_truncated_entry(tmp_path):
    cache = DiskCache(tmp_path)
    path = cache.store("kind", "k1", {"a": np.arange(100.0)})
    path.write_bytes(path.read_bytes()[:50])
    with pytest.warns(CacheWarning):
        assert cache.load("kind", "k1") is None


def test_location_from_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("CROSSING_SIM_CACHE", str(tmp_path / "here"))
    assert default_cache_dir() == tmp_path / "here"
    monkeypatch.setenv("CROSSING_SIM_CACHE", "off")
    assert default_cache_dir() is None
    disabled = DiskCache()
    assert not disabled.enabled and disabled.store("k", "x", {"a": np.ones(1)}) is None
    assert disabled.load("k", "x") is None


def test_precomputed_canonical_inputs_give_the_same_key():
    # CrossingPanel describes its inputs once (CanonicalInputs) and keys every entry from that description; the key
    # is the hash of the canonical JSON payload, whichever way it is built
    import hashlib
    import json

    from sim_core.cache import CACHE_FORMAT_VERSION, CanonicalInputs, to_jsonable
    from sim_core.track import layout_from_parameters

    inputs = {"layout": layout_from_parameters(PanelParameters()), "x": np.linspace(0, 1, 5), "inf": float("inf")}
    payload = {"kind": "k", "inputs": to_jsonable(inputs), "version": sim_core.__version__,
               "format": CACHE_FORMAT_VERSION}  # fmt: skip
    expected = hashlib.sha256(json.dumps(payload, sort_keys=True, separators=(",", ":")).encode()).hexdigest()
    assert cache_key("k", inputs) == expected
    assert cache_key("k", CanonicalInputs(inputs)) == expected
    assert cache_key("other", CanonicalInputs(inputs)) != expected
