"""The paper's study is not changed by the speed work on robust runs (scenario racing, the
``auto`` optimizer): its GA run is the same, bit for bit, as before that work.

The values were recorded from commit 9605852 (before issue 26's changes) with
``pidga.tune(pidga.paper_preset(), TuneConfig(ga=GAConfig(max_generations=8), seed=0))``, the
paper's objective (the preset then ran without the margin screen, as ``stability="off"`` and
``pidga reproduce`` do now)."""

from __future__ import annotations

import pidga
from pidga.optim.ga import GAConfig
from pidga.tuning.config import TuneConfig

BEST_GAINS = [
    "0x1.2657a150e0d39p+6",
    "0x1.43dcc6df01581p+5",
    "0x1.52f6757f394fep+3",
    "0x1.0bfcae7ce82d5p+6",
    "0x1.c9c55a0e9c476p+5",
    "0x1.f91c8f09df3f8p+2",
]
BEST_PER_GENERATION = [
    "0x1.d2b4481a7b3f3p-1",
    "0x1.d2b4481a7b3f3p-1",
    "0x1.d02a4b943e9dcp-1",
    "0x1.c31a16936e3dcp-1",
    "0x1.905ba3ac705c8p-1",
    "0x1.82192056989c8p-1",
    "0x1.6ea010ad3c74cp-1",
    "0x1.e83cb3392ba78p-2",
]


def test_the_papers_ga_run_is_unchanged_bit_for_bit():
    result = pidga.tune(pidga.paper_preset(), TuneConfig(ga=GAConfig(max_generations=8), seed=0, stability="off"))
    assert result.optimizer == "ga" and result.ga.evaluations == 146
    assert [v.hex() for v in result.best.gains.to_vector()[0]] == BEST_GAINS
    assert [float(b).hex() for b in result.ga.best] == BEST_PER_GENERATION
