import math
from dataclasses import fields

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binomtest

from eval import forced_choice as fc
from recon.errors import ReconError


def _r(trial, rater, left, right, choice, catch="", automatic=False):
    return fc.Response("s", trial, rater, left, right, choice, catch, 1000, automatic,
                       "2026-01-02T03:04:05+00:00")


def test_columns_match_the_response_fields():
    assert fc.COLUMNS == tuple(f.name for f in fields(fc.Response))


def test_wilson_interval_by_hand_and_scipy():
    # p = 0.8, n = 10, z = 1.96: centre = (0.8 + z²/20) / (1 + z²/10) = 0.71674,
    # half width = z / (1 + z²/10) * sqrt(0.016 + z²/400) = 0.22658.
    low, high = fc.wilson_interval(8, 10)
    assert low == pytest.approx(0.490162, abs=1e-6)
    assert high == pytest.approx(0.943318, abs=1e-6)
    for k, n in [(8, 10), (0, 5), (3, 3), (17, 40)]:
        ci = binomtest(k, n).proportion_ci(method="wilson")
        assert fc.wilson_interval(k, n) == pytest.approx((ci.low, ci.high), abs=1e-12)
    assert fc.wilson_interval(0, 0) == (0.0, 1.0)


def test_sign_test_by_hand_and_scipy():
    # 7 wins, 1 loss: 2 * (C(8,0) + C(8,1)) / 2^8 = 18 / 256.
    assert fc.sign_test(7, 1) == pytest.approx(18 / 256)
    for w, loss in [(7, 1), (1, 7), (5, 5), (30, 12), (0, 9), (100, 80)]:
        assert fc.sign_test(w, loss) == pytest.approx(binomtest(w, w + loss).pvalue, rel=1e-9)
    assert fc.sign_test(0, 0) == 1.0


def test_tally_score_interval_sign_test_and_position_bias():
    # A = "ours". 7 wins (5 shown left), 2 ties, 1 loss (ours on the right, "left" chosen).
    rows = [_r(f"t{k}", "r1", "ours", "base", "left") for k in range(5)]
    rows += [_r(f"t{k}", "r1", "base", "ours", "right") for k in range(5, 7)]
    rows += [_r("t7", "r1", "ours", "base", "equal"), _r("t8", "r1", "base", "ours", "equal")]
    rows += [_r("t9", "r1", "base", "ours", "left")]
    result = fc.tally(rows, reference="ours")
    (c,) = result.comparisons
    assert (c.method_a, c.method_b, c.judge, c.automatic) == ("ours", "base", "people", False)
    assert (c.n, c.wins, c.ties, c.losses) == (10, 7, 2, 1)
    assert c.score == pytest.approx(80.0)  # 100 (7 + 2/2) / 10
    assert (c.ci_low, c.ci_high) == pytest.approx((49.01625, 94.33178), abs=1e-4)
    assert c.sign_p == pytest.approx(18 / 256)
    assert c.left_share == pytest.approx(6 / 8)  # 5 wins on the left + the loss on the left


def test_reference_orients_the_comparison_and_default_is_alphabetical():
    rows = [_r("t1", "r1", "zeta", "alpha", "left"), _r("t2", "r1", "alpha", "zeta", "left")]
    (c,) = fc.tally(rows, reference="zeta").comparisons
    assert (c.method_a, c.wins, c.losses) == ("zeta", 1, 1)
    (c,) = fc.tally(rows).comparisons
    assert c.method_a == "alpha"


def test_catch_exclusion_rule_and_catch_trials_never_scored():
    good = [_r("c1", "good", "ours", "ours", "equal", "identical"),
            _r("c2", "good", "ours", "base", "left", "broken-right"),
            _r("c3", "good", "base", "ours", "left", "broken-left")]  # failed: 1 of 3 > 0.25
    bad = [_r("c1", "bad", "ours", "ours", "left", "identical"),
           _r("c2", "bad", "ours", "base", "left", "broken-right")]  # failed 1 of 2
    real = [_r("t1", "good", "ours", "base", "left"), _r("t1", "bad", "ours", "base", "right"),
            _r("t1", "none", "ours", "base", "right")]
    strict = fc.tally(good + bad + real, "ours", max_catch_failure=0.25)
    assert {r.rater: (r.answered, r.failed, r.excluded) for r in strict.raters} == {
        "good": (3, 1, True), "bad": (2, 1, True), "none": (0, 0, False)}
    (c,) = strict.comparisons
    assert (c.n, c.losses) == (1, 1)  # only the rater without catch trials remains
    lenient = fc.tally(good + bad + real, "ours", max_catch_failure=0.4)
    assert [r.rater for r in lenient.raters if r.excluded] == ["bad"]
    (c,) = lenient.comparisons
    assert (c.n, c.wins, c.losses, c.raters) == (2, 1, 1, 2)  # no catch row counted
    assert "1 of 3 raters excluded (bad)" in lenient.rule()
    assert "40 %" in lenient.rule()


def test_automatic_judges_are_tallied_apart_and_labelled():
    rows = [_r("t1", "p1", "ours", "base", "left"),
            _r("t1", "proxy:E-metrics", "ours", "base", "right", automatic=True)]
    result = fc.tally(rows, "ours")
    judges = {c.judge: (c.automatic, c.wins, c.losses) for c in result.comparisons}
    assert judges == {"people": (False, 1, 0), "proxy:E-metrics": (True, 0, 1)}
    table = fc.markdown_table(result, "Table 2")
    assert "| ours vs base | proxy:E-metrics (automatic) |" in table
    assert "| ours vs base | people | 1 | 1 | 1 | 0 | 0 | 100.0 | [20.7, 100.0] | 1 | 1.00 |" \
        in table
    assert table.startswith("### Table 2")


def test_round_trip_and_malformed_rows_reported_with_line_numbers(tmp_path):
    rows = [_r("t1", "r1", "ours", "base", "left"), _r("t2", "r1", "base", "ours", "equal")]
    path = fc.write_responses(rows, tmp_path / "r.csv")
    assert fc.read_responses(path).responses == tuple(rows)
    text = path.read_text().splitlines()
    good = text[1]
    bad_lines = [
        good.replace(",left,", ",maybe,").replace("t1", "t3"),  # line 4: bad choice
        "s,t4,r1,ours",  # line 5: too few fields
        good.replace("t1", "t5").replace(",1000,", ",-3,"),  # line 6: bad time
        good,  # line 7: duplicate of line 2
        good.replace("t1", "t6").replace(",false,", ",yes,"),  # line 8: bad automatic
        good.replace("t1", "t7").replace(",ours,base,", ",ours,ours,"),  # line 9: same method
        good.replace("t1", "t8").replace(",,", ",wrong-kind,", 1),  # line 10: bad catch
        good.replace("t1", "t9"),  # line 11: fine
    ]
    path.write_text("\n".join(text + bad_lines) + "\n")
    parsed = fc.read_responses(path)
    assert [p.line for p in parsed.problems] == [4, 5, 6, 7, 8, 9, 10]
    assert "choice" in parsed.problems[0].message and "'maybe'" in parsed.problems[0].message
    assert "duplicate" in parsed.problems[3].message
    assert [r.trial for r in parsed.responses] == ["t1", "t2", "t9"]


def test_line_numbers_count_quoted_newlines(tmp_path):
    header = ",".join(fc.COLUMNS)
    path = tmp_path / "r.csv"
    path.write_text(f'{header}\n"multi\nline",t1,r1,a,b,left,,5,false,\ns,t2,r1,a,b,up,,5,false,\n')
    parsed = fc.read_responses(path)
    assert len(parsed.responses) == 1 and parsed.responses[0].study == "multi\nline"
    assert [p.line for p in parsed.problems] == [4]


def test_missing_header_is_an_error(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("study,trial\ns,t1\n")
    with pytest.raises(ReconError, match="lacks columns"):
        fc.read_responses(path)
    with pytest.raises(ReconError, match="not found"):
        fc.read_responses(tmp_path / "absent.csv")


def _metrics(values: dict[str, dict[str, float]]) -> pd.DataFrame:
    return pd.DataFrame([{"scene": s, "metric": m, "value": v}
                         for s, per in values.items() for m, v in per.items()])


def test_proxy_judge_decides_by_lower_mean_metric():
    ours = _metrics({"a": {"E_H-col": 10.0, "E_HO-col": 20.0}, "b": {"E_H-col": 5.0},
                     "c": {"E_H-col": 7.0}, "d": {"E_H-col": float("nan")}})
    base = _metrics({"a": {"E_H-col": 30.0, "E_HO-col": 40.0}, "b": {"E_H-col": 5.0},
                     "c": {"E_H-col": 3.0}, "d": {"E_H-col": 1.0}})
    trials = [fc.ProxyTrial("s", "t1", "a", "base", "ours"),  # ours lower -> right
              fc.ProxyTrial("s", "t2", "b", "ours", "base"),  # equal
              fc.ProxyTrial("s", "t3", "c", "ours", "base"),  # base lower -> right
              fc.ProxyTrial("s", "t4", "d", "ours", "base"),  # NaN: not judged
              fc.ProxyTrial("s", "t5", "zzz", "ours", "base")]  # no metrics: not judged
    responses, skipped = fc.proxy_judge(trials, {"ours": ours, "base": base})
    assert [(r.trial, r.choice) for r in responses] == [("t1", "right"), ("t2", "equal"),
                                                       ("t3", "right")]
    assert all(r.automatic and r.rater == "proxy:E-metrics" for r in responses)
    assert len(skipped) == 2 and "t4" in skipped[0]
    (c,) = fc.tally(responses, "ours").comparisons
    assert (c.wins, c.ties, c.losses, c.automatic) == (1, 1, 1, True)


def test_proxy_judge_tolerance_and_metric_choice():
    ours = _metrics({"a": {"err": 1.00, "other": 9.0}})
    base = _metrics({"a": {"err": 1.04, "other": 0.0}})
    trial = [fc.ProxyTrial("s", "t1", "a", "ours", "base")]
    (r,), _ = fc.proxy_judge(trial, {"ours": ours, "base": base}, "GT-error", ["err"])
    assert (r.choice, r.rater) == ("left", "proxy:GT-error")
    (r,), _ = fc.proxy_judge(trial, {"ours": ours, "base": base}, metric_names=["err"],
                             tolerance=0.05)
    assert r.choice == "equal"
    (r,), _ = fc.proxy_judge(trial, {"ours": ours, "base": base})  # mean 5.0 vs 0.52
    assert r.choice == "right"


def test_proxy_judge_rejects_bad_tables():
    trial = [fc.ProxyTrial("s", "t1", "a", "ours", "base")]
    with pytest.raises(ReconError, match="expected scene, metric, value"):
        fc.proxy_judge(trial, {"ours": pd.DataFrame({"x": [1]}), "base": pd.DataFrame()})
    with pytest.raises(ReconError, match="no metrics table for method 'base'"):
        fc.proxy_judge(trial, {"ours": _metrics({"a": {"e": 1.0}})})


def test_left_share_is_nan_without_sided_answers():
    (c,) = fc.tally([_r("t1", "r", "a", "b", "equal")]).comparisons
    assert math.isnan(c.left_share) and c.score == 50.0
    assert np.isclose(c.sign_p, 1.0)
