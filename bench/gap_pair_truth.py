"""A blind benchmark's pair case, its true effects fitted jointly from their true values.

Tells a forward selection that missed the second effect (the pair, fitted jointly,
closes what the selection's rules ask) from data that do not show it (it does not):

    .venv/bin/python bench/gap_pair_truth.py --seed 150009 --model drive

prints, for each order of the two effects, the validation and HOLDOUT gap closed by the
first alone and by both fitted together, and the share of the validation gap the first
leaves that the second closes (forward selection asks for ``MIN_GAP_CLOSED``) and of the
nominal one (``MIN_STEP_SHARE``). The seeds are those of ``bench/gap_benchmark.json``.
"""
from __future__ import annotations

import argparse

from tendon_sim.gap import benchmark
from tendon_sim.gap import diagnose as gap
from tendon_sim.gap.benchmark import SCENARIOS


def pair_case(model_name: str, seed: int):
    """The case's TRAIN and TEST runs, its effect library, its true effects and the loop
    it is declared to run under, as the benchmark makes them (the diagnosis itself is not
    run)."""
    made = {}

    def keep(model, train, test, controller=None, **_):
        made.update(train=train, test=test, controller=controller)
        return {"verdict": {"effect": "none", "location": "", "gap_closed": 0.0,
                            "effects": []}}

    run_pair = benchmark._run_pair

    def keep_effects(name, effects, *args, **kwargs):
        made["effects"] = effects
        return run_pair(name, effects, *args, **kwargs)

    benchmark.diagnose, benchmark._run_pair = keep, keep_effects
    try:
        case = benchmark.run_case(model_name, seed, pair=True)
    finally:
        benchmark.diagnose, benchmark._run_pair = gap.diagnose, run_pair
    return (made["train"], made["test"], made["effects"], case["truth"]["effects"],
            made["controller"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, required=True)
    parser.add_argument("--model", required=True, choices=sorted(SCENARIOS))
    args = parser.parse_args()
    scenario = SCENARIOS[args.model]
    model = scenario.model
    train, test, effects, truth, controller = pair_case(args.model, args.seed)
    parts = [next(e for e in effects if (e.name, e.location) == (t["effect"], t["location"]))
             for t in truth]
    values = [tuple(t["params"].values()) for t in truth]
    validating = gap.validation_blocks(train.t, gap.VALIDATION)
    # The case's own loop: a closed-loop case draws its gains (and kind) per case.
    setup = gap.choose_replay(model, train, "auto", None, controller, test)
    blocks, count = gap.numbered_blocks(train.t, validating)
    nominal_train, nominal_test = setup.residual(model, train), setup.residual(model, test)
    fitting = gap._Fitting(model, train, validating, test, setup, effects,
                           (gap._rms(nominal_train[~validating]),
                            gap._rms(nominal_train[validating]), gap._rms(nominal_test)),
                           blocks, count)
    print(f"$ .venv/bin/python bench/gap_pair_truth.py --seed {args.seed} --model {args.model}")
    print(f"truth: {truth}; nominal validation NRMSE {fitting.nominal_rms[1]:.4f}")
    for order in ((0, 1), (1, 0)):
        steps = [gap._Step(parts[i], values[i], 0.0, 0.0) for i in order]
        alone = gap._refit_together(fitting, steps[:1])[0]
        first, both = gap._refit_together(fitting, steps)
        before = max(alone.selection, first.selection)
        print(f"{parts[order[0]].name} then {parts[order[1]].name}: first alone "
              f"{alone.selection:.3f} (HOLDOUT {alone.holdout:.3f}), both {both.selection:.3f} "
              f"(HOLDOUT {both.holdout:.3f}); the second closes "
              f"{(both.selection - before) / max(1.0 - before, 1e-12):.1%} of what the first "
              f"leaves, {both.selection - before:.1%} of the nominal gap")


if __name__ == "__main__":
    main()
