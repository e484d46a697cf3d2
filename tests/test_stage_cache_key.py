"""The stage cache's key is the same in every process: a settings object holding sets (whose
iteration order follows the process's string-hash seed) must not change it."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass

from recon.stage_cache import canonical

PROGRAM = """
from recon.config import compose_config
from recon.stage_settings import stage_settings
from recon.stage_cache import canonical
s = stage_settings(compose_config(["+experiment=smoke"]))
print(canonical(s.humans) + canonical(s.joint))
"""


@dataclass(frozen=True)
class _Settings:
    terms: frozenset
    weights: dict


def test_sets_and_dicts_are_written_in_sorted_order():
    a = _Settings(frozenset({"sil", "depth", "inter"}), {"b": 1, "a": {2, 1}})
    assert canonical(a) == ("_Settings(terms={'depth', 'inter', 'sil'}, "
                            "weights={'a': {1, 2}, 'b': 1})")


def test_the_stage_settings_key_does_not_follow_the_hash_seed():
    outs = set()
    for seed in ("1", "2", "3"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        done = subprocess.run([sys.executable, "-c", PROGRAM], env=env, capture_output=True,
                              text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        outs.add(done.stdout)
    assert len(outs) == 1
