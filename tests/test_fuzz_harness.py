"""The fuzz targets (``make fuzz``, atheris) stay runnable: their one-input check passes on the
project's own files and on deterministic mutations of them (truncations, flipped bytes), so a
crash the fuzzer would find in the first seconds is found here."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
spec = importlib.util.spec_from_file_location("fuzz_readers", ROOT / "fuzz" / "readers.py")
fuzz = importlib.util.module_from_spec(spec)
spec.loader.exec_module(fuzz)


@pytest.mark.parametrize("fmt", fuzz.FORMATS)
def test_the_readers_fuzz_target_on_seeds_and_mutations(fmt, tmp_path):
    seeds = fuzz.seeds(fmt)[:3]
    assert seeds, f"no {fmt} files to seed the fuzzer"
    rng = np.random.default_rng(7)
    for seed in seeds:
        data = seed.read_bytes()
        fuzz.check(data, fmt, str(tmp_path))
        for _ in range(8):
            cut = data[: int(rng.integers(0, len(data) + 1))]
            fuzz.check(cut, fmt, str(tmp_path))
            flipped = bytearray(data)
            for k in rng.integers(0, len(data), size=4):
                flipped[k] = int(rng.integers(0, 256))
            fuzz.check(bytes(flipped), fmt, str(tmp_path))
