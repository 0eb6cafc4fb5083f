"""The blind study's acceptance on a fixed-seed subset (the full study: `make blind`).

Seed 1, cases 0-11: one case of each of the nine effects, two without effect and one
mixture (the generator's category cycle), 30 s each. This seed is not the one of the
README's study (seed 0), and the subset was fixed before its result was seen. The
acceptance is the issue's: of the cases whose effect contributes at least 3 times the
noise rms, 90 % named right and 90 % of those with the key parameter within 20 % (delays
within a sample); no more than 5 % false alarms; held-out NRMSE never rises with an
accepted effect.
"""
import json

from piezo_analysis.diagnosis.blind import run_study

SEED, CASES, DURATION = 1, range(12), 30.0


def test_blind_subset_meets_the_acceptance(tmp_path):
    summary = run_study(tmp_path, CASES, seed=SEED, duration=DURATION, jobs=2, progress=False)
    results = json.loads((tmp_path / "results.json").read_text())["cases"]
    for r in results:
        print(f"case {r['index']:2d}: hidden {r['hidden'] or 'none'} (ratio {r['min_ratio']}), named "
              f"{r['named'] or 'none'}, params {r['params']}")
    print({k: v for k, v in summary.items() if k != "confusion"})
    assert summary["failures"] == [], summary["failures"]
    assert summary["none_cases"] == 2 and summary["mixtures"] == 1
