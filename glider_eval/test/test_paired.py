"""The paired comparison (glider_eval.paired) against oracles worked out by hand."""

from __future__ import annotations

import itertools
import json
import math
import random

import numpy as np
import pytest

from glider_eval import paired
from glider_eval.results import ResultRow


def row(controller, seed, *, preset="weak", variant="paper", study="comparison", status="ok", lateral=100.0,
        deflection=500.0, time_h=10.0, reconfigured=True, energy=120.0, leader=1, modes=4, run_id=None):
    ok = status == "ok"
    return ResultRow(run_id=run_id or f"{study}-{controller}-{variant}-{preset}-{seed}", study=study,
                     controller=controller, variant=variant, scenario=preset or "default", preset=preset, seed=seed,
                     params_json="", status=status, error="", reconfiguration_time_h=time_h if ok and reconfigured
                     else None, reconfigured=reconfigured if ok else None,
                     max_relative_deflection_m=deflection if ok else None,
                     lateral_distance_std_m=lateral if ok else None,
                     average_energy_kj=energy if ok else None, leader_switches=leader if ok else None, wall_s=1.0,
                     digest="", record="", mode_switches=modes if ok else None, steps=9000)


def stat(analysis, indicator, reference="conventional_mpc/paper", group="weak", study="comparison"):
    found = [s for s in analysis.stats if s.indicator == indicator and s.reference.label == reference
             and s.group == group and s.study == study]
    assert len(found) == 1, found
    return found[0]


def test_constant_improvement_gives_its_value_and_the_exact_signed_rank_p():
    rows = [row("enhanced_dmpc", s, lateral=90.0 + s) for s in range(1, 11)]
    rows += [row("conventional_mpc", s, lateral=95.0 + s) for s in range(1, 11)]
    s = stat(paired.paired_statistics(rows), "lateral_distance_std_m")
    assert s.n == 10 and s.seeds == tuple(range(1, 11))
    np.testing.assert_allclose(s.differences, -5.0)
    assert s.mean_diff.value == pytest.approx(-5.0) and s.mean_diff.low == s.mean_diff.high == pytest.approx(-5.0)
    # Ten differences of one sign: the exact two-sided signed-rank p is 2 / 2**10.
    assert s.p_value == pytest.approx(2.0 / 1024.0)
    assert (s.subject_lower, s.equal, s.subject_higher) == (10, 0, 0)
    expected_rel = [-5.0 / (95.0 + k) for k in range(1, 11)]
    assert s.median_rel.value == pytest.approx(float(np.median(expected_rel)))


def test_pairing_is_by_seed_whatever_the_row_order():
    rng = random.Random(3)
    rows = [row("enhanced_dmpc", s, lateral=50.0 + 3 * s) for s in range(1, 9)]
    rows += [row("conventional_mpc", s, lateral=60.0 + (s % 3)) for s in range(1, 9)]
    shuffled = rows[:]
    rng.shuffle(shuffled)
    a = stat(paired.paired_statistics(rows), "lateral_distance_std_m")
    b = stat(paired.paired_statistics(shuffled), "lateral_distance_std_m")
    expected = [(50.0 + 3 * s) - (60.0 + (s % 3)) for s in range(1, 9)]
    np.testing.assert_array_equal(a.differences, expected)
    np.testing.assert_array_equal(b.differences, expected)
    assert a.mean_diff == b.mean_diff and a.median_rel == b.median_rel  # seeded: the same interval


def test_a_failed_run_removes_its_seed_from_the_pair_and_is_counted():
    rows = [row("enhanced_dmpc", s) for s in range(1, 7)]
    rows += [row("conventional_mpc", s, status="failed" if s == 4 else "ok") for s in range(1, 7)]
    analysis = paired.paired_statistics(rows)
    for indicator in paired.INDICATOR_DIRECTION:
        s = stat(analysis, indicator)
        assert (s.n_seeds, s.n_not_ok, s.n) == (6, 1, 5) and 4 not in s.seeds


def test_reconfiguration_time_on_seeds_where_both_reconfigured_and_success_by_mcnemar():
    rows = [row("enhanced_dmpc", s, time_h=8.0) for s in range(1, 11)]
    rows += [row("conventional_mpc", s, time_h=12.0, reconfigured=s > 3) for s in range(1, 11)]
    analysis = paired.paired_statistics(rows)
    t = stat(analysis, "reconfiguration_time_h")
    assert (t.n, t.n_undefined) == (7, 3) and t.seeds == tuple(range(4, 11))
    (succ,) = [c for c in analysis.successes if c.reference.label == "conventional_mpc/paper"]
    assert (succ.n, succ.both, succ.only_subject, succ.only_reference, succ.neither) == (10, 7, 3, 0, 0)
    # Exact McNemar: the 3 discordant seeds all one way, binomial(3, 1/2) two-sided: 2 * 0.5**3.
    assert succ.p_value == pytest.approx(0.25)


def test_holm_over_the_whole_family_of_the_study():
    gen = np.random.default_rng(11)
    rows = []
    for preset, shift in (("weak", -4.0), ("moderate", -0.5), ("strong", 0.0)):
        base = 100.0 + 10.0 * gen.standard_normal(12)
        noise = gen.standard_normal(12)
        rows += [row("enhanced_dmpc", s + 1, preset=preset, lateral=base[s] + shift + noise[s],
                     deflection=400.0 + s, energy=120.0 + noise[s]) for s in range(12)]
        rows += [row("adrc", s + 1, preset=preset, lateral=base[s], deflection=410.0 + s, energy=120.0)
                 for s in range(12)]
    analysis = paired.paired_statistics(rows)
    tests = [x for x in analysis.stats + analysis.successes if x.p_value is not None]
    m = len(tests)
    assert m >= 3 * len(paired.INDICATOR_DIRECTION)
    # Holm by hand: sort ascending, p_(i) * (m - i), running maximum, capped at 1.
    order = sorted(range(m), key=lambda i: tests[i].p_value)
    expected, running = {}, 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * tests[i].p_value))
        expected[i] = running
    for i, t in enumerate(tests):
        assert t.p_holm == pytest.approx(expected[i], rel=1e-12)
        assert t.significant_holm == (expected[i] <= paired.FAMILY_ALPHA)


def test_bootstrap_interval_of_the_mean_is_close_to_the_t_interval_and_seeded():
    from scipy import stats

    gen = np.random.default_rng(5)
    d = gen.normal(-3.0, 2.0, size=60)
    rows = [row("enhanced_dmpc", s + 1, lateral=100.0 + d[s]) for s in range(60)]
    rows += [row("conventional_mpc", s + 1, lateral=100.0) for s in range(60)]
    s = stat(paired.paired_statistics(rows), "lateral_distance_std_m")
    half_t = stats.t.ppf(0.975, 59) * d.std(ddof=1) / math.sqrt(60)
    assert s.mean_diff.low == pytest.approx(d.mean() - half_t, abs=0.25 * half_t)
    assert s.mean_diff.high == pytest.approx(d.mean() + half_t, abs=0.25 * half_t)
    again = stat(paired.paired_statistics(rows), "lateral_distance_std_m")
    assert again.mean_diff == s.mean_diff


@pytest.mark.parametrize("factor, verdict", [(0.58, "consistent"), (0.9, "smaller than claimed"),
                                             (0.3, "larger than claimed"), (1.2, "opposite")])
def test_the_papers_claim_is_checked_against_the_interval(factor, verdict):
    gen = np.random.default_rng(2)
    base = 300.0 + 50.0 * gen.standard_normal(40)
    rows = [row("enhanced_dmpc", s + 1, lateral=factor * base[s] * (1 + 0.02 * gen.standard_normal()))
            for s in range(40)]
    rows += [row("adrc", s + 1, lateral=base[s]) for s in range(40)]
    (claim,) = [c for c in paired.paired_statistics(rows).claims if c.group == "weak"]
    assert claim.claimed == 0.42 and claim.n == 40
    assert claim.reduction.low < 1.0 - factor < claim.reduction.high
    assert claim.verdict == verdict


def test_ablation_is_paired_against_the_full_dmpc_of_the_comparison():
    rows = [row("enhanced_dmpc", s, lateral=80.0) for s in range(1, 6)]
    rows += [row("enhanced_dmpc", s, study="ablation", variant="no_blending", lateral=80.0 + s) for s in range(1, 6)]
    s = stat(paired.paired_statistics(rows), "lateral_distance_std_m", reference="enhanced_dmpc/paper",
             study="ablation")
    assert s.subject.label == "enhanced_dmpc/no_blending"
    np.testing.assert_array_equal(s.differences, [1.0, 2.0, 3.0, 4.0, 5.0])


def test_two_runs_of_one_arm_on_one_seed_is_an_error_naming_both():
    rows = [row("enhanced_dmpc", 1, run_id="a"), row("enhanced_dmpc", 1, run_id="b"), row("adrc", 1)]
    with pytest.raises(ValueError, match="two runs of group weak seed 1: a and b"):
        paired.paired_statistics(rows)


def test_one_run_per_arm_gives_the_difference_without_interval_or_test_claim_says_so():
    rows = [row("enhanced_dmpc", 7, preset="", lateral=30.0), row("adrc", 7, preset="", lateral=50.0)]
    analysis = paired.paired_statistics(rows)
    s = stat(analysis, "lateral_distance_std_m", reference="adrc/paper", group="default")
    assert s.mean_diff.value == -20.0 and s.mean_diff.low is None and s.p_value == pytest.approx(1.0)
    (claim,) = analysis.claims
    assert claim.reduction.value == pytest.approx(0.4) and claim.verdict == "one run: no interval"


def test_written_files_hold_every_stat_and_no_nan(tmp_path):
    rows = [row("enhanced_dmpc", s, lateral=90.0 + s, leader=0) for s in range(1, 6)]
    rows += [row("conventional_mpc", s, lateral=95.0, leader=0) for s in range(1, 6)]
    analysis = paired.paired_statistics(rows)
    csv_path, json_path = paired.write_paired(tmp_path, analysis)
    text = csv_path.read_text()
    assert text.count("\n") == 1 + len(analysis.stats) and "nan" not in text.lower()
    doc = json.loads(json_path.read_text())
    assert len(doc["stats"]) == len(analysis.stats) and doc["bootstrap_resamples"] >= 10_000
    leader = [s for s in doc["stats"] if s["indicator"] == "leader_switches"][0]
    assert leader["n_zero_reference"] == 5 and leader["relative_differences"] == [None] * 5
    assert "lateral_distance_std_m" in paired.format_tables(analysis)
    markdown = (tmp_path / paired.PAIRED_MARKDOWN).read_text()
    # One markdown row per lower-is-better stat and per McNemar table, plus the claim row.
    table_rows = [line for line in markdown.splitlines() if line.startswith("| ") and not line.startswith("| group")]
    lower = [s for s in analysis.stats if s.lower_is_better]
    assert len(table_rows) == len(lower) + len(analysis.successes) + len(analysis.claims)


def test_arms_cover_both_baseline_variants():
    rows = [row(c, s, variant=v) for s in (1, 2) for c, v in itertools.chain(
        [("enhanced_dmpc", "paper")], itertools.product(("conventional_mpc", "adrc"), ("paper", "tuned")))]
    labels = {(a.label, b.label) for a, b in paired.pairs_of(rows)}
    assert labels == {("enhanced_dmpc/paper", f"{c}/{v}") for c in ("conventional_mpc", "adrc")
                      for v in ("paper", "tuned")}


@pytest.mark.parametrize("low, high, verdict", [(-0.1, 0.5, "inconclusive"), (-0.1, 0.3, "not shown"),
                                                (0.0, 0.3, "not shown"), (0.05, 0.42, "consistent"),
                                                (0.43, 0.6, "larger than claimed"), (-0.3, -0.01, "opposite"),
                                                (None, None, "one run: no interval")])
def test_claim_verdicts_at_their_edges(low, high, verdict):
    assert paired.claim_verdict(paired.Interval(0.2, low, high), 0.42) == verdict


def test_the_ablation_figure_has_a_column_per_variant_with_its_seeds():
    """paired_figure(study='ablation'): each ablated variant against the full DMPC, one column each,
    every seed's relative difference drawn (the comparison's columns are its baselines)."""
    from glider_eval.figures import paired_figure

    rows = [row("enhanced_dmpc", s, lateral=100.0 + s) for s in range(1, 7)]
    rows += [row("enhanced_dmpc", s, study="ablation", variant="no_blending", lateral=110.0 + s) for s in range(1, 7)]
    rows += [row("enhanced_dmpc", s, study="ablation", variant="no_fallback", lateral=90.0 + s) for s in range(1, 5)]
    analysis = paired.paired_statistics(rows)
    fig = paired_figure(analysis, "weak", "ablation")
    lateral = [ax for ax in fig.axes if ax.get_title() == "lateral_distance_std_m"][0]
    labels = [t.get_text().replace("\n", " ") for t in lateral.get_xticklabels()]
    assert labels == ["DMPC no_blending", "DMPC no_fallback"], labels
    from matplotlib.collections import PathCollection

    points = sorted(len(c.get_offsets()) for c in lateral.collections if isinstance(c, PathCollection))
    assert points == [4, 6]
    assert "variant - full DMPC" in fig.axes[0].get_ylabel()


def test_more_than_four_variants_get_a_grid_of_panels_with_readable_labels():
    from glider_eval.figures import paired_figure

    variants = ["v_a", "v_b", "v_c", "v_d", "v_e"]
    rows = [row("enhanced_dmpc", s, lateral=100.0 + s) for s in range(1, 5)]
    rows += [row("enhanced_dmpc", s, study="ablation", variant=v, lateral=95.0 + s + k)
             for k, v in enumerate(variants) for s in range(1, 5)]
    fig = paired_figure(paired.paired_statistics(rows), "weak", "ablation")
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert len({round(ax.get_position().y0, 3) for ax in panels}) == 2  # two rows of panels
    lateral = [ax for ax in panels if ax.get_title() == "lateral_distance_std_m"][0]
    assert [t.get_text() for t in lateral.get_xticklabels()] == variants
