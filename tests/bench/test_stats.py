"""The paired statistics of the report: wins, losses, ties and the exact McNemar test."""

import math

import pytest

from ropeplan.bench import filled_document, mcnemar_exact, paired, paired_rows, paired_table


def test_mcnemar_exact_is_the_two_sided_binomial_tail_of_the_discordant_pairs():
    # 5 wins, 0 losses: P[X <= 0] = 1/32 for X ~ Bin(5, 1/2), doubled
    assert mcnemar_exact(5, 0) == pytest.approx(2 / 32)
    assert mcnemar_exact(0, 5) == pytest.approx(2 / 32)
    # 6 wins, 1 loss: 2 * (C(7,0) + C(7,1)) / 2^7 = 16/128
    assert mcnemar_exact(6, 1) == pytest.approx(16 / 128)
    # 10 wins, 2 losses: 2 * (1 + 12 + 66) / 4096, the smallest split here below 0.05
    assert mcnemar_exact(10, 2) == pytest.approx(2 * 79 / 4096)
    assert mcnemar_exact(10, 2) < 0.05 < mcnemar_exact(9, 3)
    # an even split and no discordant seed at all: no evidence either way
    assert mcnemar_exact(3, 3) == 1.0 and mcnemar_exact(0, 0) == 1.0


def test_mcnemar_exact_agrees_with_scipy_where_it_is_installed():
    stats = pytest.importorskip("scipy.stats")
    for wins, losses in [(1, 0), (4, 1), (7, 2), (12, 3), (20, 9), (8, 8)]:
        expected = stats.binomtest(wins, wins + losses, 0.5).pvalue
        assert mcnemar_exact(wins, losses) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("bad", [-1, 1.5, True, "2"])
def test_mcnemar_exact_names_a_bad_count(bad):
    with pytest.raises(ValueError, match="wins: expected a non-negative integer"):
        mcnemar_exact(bad, 1)


def test_paired_counts_only_the_seeds_both_methods_ran():
    ref = {0: True, 1: True, 2: False, 3: True, 4: False, 9: True}
    other = {0: False, 1: True, 2: True, 3: False, 4: False, 7: True}
    row = paired(ref, other)
    assert row["seeds"] == 5  # 9 and 7 ran for one method only
    assert (row["wins"], row["losses"], row["ties"]) == (2, 1, 2)
    assert row["won_seeds"] == [0, 3] and row["lost_seeds"] == [2]
    assert row["p_value"] == pytest.approx(1.0)  # 2 * (1 + 3) / 8, capped at 1


def _rec(seed, ok):
    return {"seed": seed, "success": ok}


def test_paired_rows_compare_each_baseline_of_a_task_with_the_reference():
    groups = {
        ("untangle", "signature"): [_rec(s, True) for s in range(12)],
        ("untangle", "tamp5"): [_rec(s, s >= 10) for s in range(12)],
        ("untangle", "no-signature"): [_rec(s, s % 2 == 0) for s in range(6)],
        ("pulling", "tamp5"): [_rec(0, True)],  # no reference on this task: no row
    }
    rows = paired_rows(groups)
    assert [(r["task"], r["method"]) for r in rows] == [("untangle", "no-signature"), ("untangle", "tamp5")]
    nosig, tamp = rows
    assert (nosig["seeds"], nosig["wins"], nosig["losses"]) == (6, 3, 0)
    assert (tamp["wins"], tamp["losses"], tamp["ties"]) == (10, 0, 2)
    assert tamp["p_value"] == pytest.approx(2 / 2**10)
    table = paired_table(rows)
    assert "| untangle | signature | tamp5 | 12 | 10 | 0 | 2 | 0.002 | 0, 1, 2, 3, 4, 5, 6, 7, 8, 9 | - |" in table
    assert math.isclose(nosig["p_value"], 0.25)


def test_the_paired_block_of_a_document_is_filled():
    rows = paired_rows({("t", "signature"): [_rec(0, True)], ("t", "wang"): [_rec(0, False)]})
    doc = "x\n<!-- ropeplan report -->\nold\n<!-- /ropeplan report -->\n"
    doc += "<!-- ropeplan paired -->\nold\n<!-- /ropeplan paired -->\n"
    text = filled_document(doc, [], pair_rows=rows)
    assert "| t | signature | wang | 1 | 1 | 0 | 0 | 1 | 0 | - |" in text and "\nold\n" not in text


def test_fisher_exact_is_the_two_sided_hypergeometric_test():
    from ropeplan.bench.stats import fisher_exact

    # 14/25 against 22/25: P(table) summed over tables no more likely than the observed, by hand from the
    # hypergeometric (36 successes of 50, 25 in each row): 0.02548 (SciPy's fisher_exact gives the same)
    assert fisher_exact(14, 25, 22, 25) == pytest.approx(0.025476633217307, rel=1e-12)
    assert fisher_exact(22, 25, 22, 25) == pytest.approx(1.0)  # the same count: nothing to tell them apart
    assert fisher_exact(0, 5, 5, 5) == pytest.approx(2 / 252)  # the two extreme tables of C(10, 5) = 252
    assert fisher_exact(3, 10, 7, 10) == fisher_exact(7, 10, 3, 10)  # two-sided: symmetric
    with pytest.raises(ValueError, match="counts of a: 6 successes of 5 trials"):
        fisher_exact(6, 5, 1, 5)


def test_against_paper_compares_the_papers_methods_with_their_published_counts():
    from ropeplan.bench.stats import against_paper, paper_table

    records = [{"seed": s, "success": s < 14} for s in range(25)]
    rows = against_paper({("untangle", "signature-paper"): records, ("untangle", "signature"): records})
    assert [(r["method"], r["success"], r["paper"]) for r in rows] == [("signature-paper", 14, (22, 25))]
    assert rows[0]["p_value"] == pytest.approx(0.025476633217307, rel=1e-12)
    assert "| untangle | signature-paper | 14/25 | 22/25 | 0.025 | different (p < 0.05) |" in paper_table(rows)
