"""The verdict's confidence: the share of bootstrap resamplings of the validation blocks
that choose it again."""
import numpy as np

from tendon_sim.gap.diagnose import CONFIDENCE, Candidate, confidence
from tendon_sim.gap.effects import Effect

BLOCKS = 12
NOMINAL = np.full(BLOCKS, 100.0)          # the nominal replay's squared residuals per block
SAMPLES = np.full(BLOCKS, 1000)


def candidate(name, sse, params=("F_c",)):
    effect = Effect(name, "force", "joint", params, (0.0,) * len(params),
                    (1.0,) * len(params), (0.5,) * len(params), apply=lambda *a: 0.0)
    gap = 1.0 - np.sqrt(np.sum(sse) / np.sum(NOMINAL))
    return Candidate(effect, {}, gap, gap, gap, block_sse=tuple(map(float, sse)))


def ranked(candidates):
    return sorted(candidates, key=lambda c: c.validation_gap_closed, reverse=True)


def test_an_effect_better_in_every_block_is_chosen_in_every_resampling():
    clear = candidate("coulomb_friction", np.full(BLOCKS, 10.0))
    other = candidate("viscous_friction", np.full(BLOCKS, 60.0))
    assert confidence(ranked([clear, other]), NOMINAL, SAMPLES, clear) == 1.0


def test_two_effects_each_better_in_half_the_blocks_share_the_resamplings():
    # Coulomb explains the first half of the run far better, the viscous law the second;
    # over all blocks the Coulomb law is ahead by a little, beyond the parsimony tie.
    first = np.r_[np.full(BLOCKS // 2, 10.0), np.full(BLOCKS // 2, 70.0)]
    second = np.r_[np.full(BLOCKS // 2, 75.0), np.full(BLOCKS // 2, 10.0)]
    a, b = candidate("coulomb_friction", first), candidate("viscous_friction", second)
    share = confidence(ranked([a, b]), NOMINAL, SAMPLES, ranked([a, b])[0])
    assert 0.2 < share < CONFIDENCE


def test_none_is_as_confident_as_the_resamplings_that_find_nothing():
    nothing = candidate("offset", np.full(BLOCKS, 99.0))      # closes 0.5 %: never a verdict
    assert confidence([nothing], NOMINAL, SAMPLES, None) == 1.0
