"""whereami_tools.stats against published values (R's fisher.test and wilcox.test, the
Wilson interval's worked value), brute-force enumeration and hand-computed approximations."""
import itertools
import math
import unittest

from whereami_tools import stats


class WilsonInterval(unittest.TestCase):
    def test_eight_of_ten(self):
        lo, hi = stats.wilson_interval(8, 10)
        self.assertAlmostEqual(lo, 0.4902, places=4)
        self.assertAlmostEqual(hi, 0.9433, places=4)

    def test_no_trials_is_uninformative(self):
        self.assertEqual(stats.wilson_interval(0, 0), (0.0, 1.0))

    def test_all_or_nothing_stays_inside_zero_one(self):
        lo, hi = stats.wilson_interval(0, 10)
        self.assertEqual(lo, 0.0)
        self.assertAlmostEqual(hi, 0.2775, places=4)
        lo, hi = stats.wilson_interval(10, 10)
        self.assertAlmostEqual(lo, 0.7225, places=4)
        self.assertEqual(hi, 1.0)

    def test_wider_with_larger_z(self):
        narrow = stats.wilson_interval(3, 5, z=1.0)
        wide = stats.wilson_interval(3, 5)
        self.assertLess(wide[0], narrow[0])
        self.assertGreater(wide[1], narrow[1])

    def test_impossible_counts_are_refused(self):
        with self.assertRaises(ValueError):
            stats.wilson_interval(11, 10)


class FisherExact(unittest.TestCase):
    def test_r_fisher_test_value(self):
        self.assertAlmostEqual(stats.fisher_exact(1, 9, 11, 3), 0.002759, places=6)

    def test_tea_tasting(self):
        self.assertAlmostEqual(stats.fisher_exact(3, 1, 1, 3), 0.4857, places=4)

    def test_balanced_table_is_one(self):
        self.assertEqual(stats.fisher_exact(3, 2, 2, 3), 1.0)

    def test_paper_table4_stuck_counts(self):
        self.assertAlmostEqual(stats.fisher_exact(2, 3, 3, 2), 1.0, places=12)

    def test_transposing_and_swapping_rows_keep_p(self):
        p = stats.fisher_exact(1, 9, 11, 3)
        self.assertAlmostEqual(stats.fisher_exact(1, 11, 9, 3), p, places=12)
        self.assertAlmostEqual(stats.fisher_exact(11, 3, 1, 9), p, places=12)

    def test_empty_and_negative_tables(self):
        self.assertEqual(stats.fisher_exact(0, 0, 0, 0), 1.0)
        with self.assertRaises(ValueError):
            stats.fisher_exact(-1, 2, 3, 4)


class MannWhitney(unittest.TestCase):
    def test_separated_samples_exact(self):
        u, p = stats.mann_whitney_u([1, 2, 3, 4, 5], [6, 7, 8, 9, 10])
        self.assertEqual(u, 0.0)
        self.assertAlmostEqual(p, 0.007937, places=6)
        u, p = stats.mann_whitney_u([6, 7, 8, 9, 10], [1, 2, 3, 4, 5])
        self.assertEqual(u, 25.0)
        self.assertAlmostEqual(p, 0.007937, places=6)

    def test_r_wilcox_test_example(self):
        # ?wilcox.test: W = 35, one-sided p = 0.1272, so two-sided 0.2544.
        x = [0.80, 0.83, 1.89, 1.04, 1.45, 1.38, 1.91, 1.64, 0.73, 1.46]
        y = [1.15, 0.88, 0.90, 0.74, 1.21]
        u, p = stats.mann_whitney_u(x, y)
        self.assertEqual(u, 35.0)
        self.assertAlmostEqual(p, 0.2544, places=4)

    def test_ties_use_the_corrected_normal_approximation(self):
        # Midranks: x = 1, 3, 3, 6, 8 -> R = 21, U = 21 - 15 = 6; m n / 2 = 15;
        # ties 3 x "2" and 3 x "3": sum(t^3 - t) = 48, var = 30/12 (12 - 48/110) = 28.909;
        # z = (|6 - 15| - 0.5) / sqrt(28.909) = 1.5809, p = 2 (1 - Phi(z)) = 0.11390.
        u, p = stats.mann_whitney_u([1, 2, 2, 3, 4], [2, 3, 3, 5, 6, 7])
        self.assertEqual(u, 6.0)
        self.assertAlmostEqual(p, 0.11390, places=5)

    def test_paper_goal_times(self):
        # 96, 96, 97 vs 81, 81: U = 6, var = 6/12 (6 - 12/20) = 2.7, z = 2.5 / sqrt(2.7).
        u, p = stats.mann_whitney_u([96, 96, 97], [81, 81])
        self.assertEqual(u, 6.0)
        self.assertAlmostEqual(p, math.erfc(2.5 / math.sqrt(2.7) / math.sqrt(2)), places=12)
        self.assertAlmostEqual(p, 0.1281, places=4)

    def test_exact_counts_match_enumeration(self):
        for m, n in itertools.product(range(1, 6), range(1, 6)):
            counts = [0] * (m * n + 1)
            for x_positions in itertools.combinations(range(m + n), m):
                u = sum(p - i for i, p in enumerate(x_positions))
                counts[u] += 1
            self.assertEqual(stats.mann_whitney_orderings(m, n), counts, (m, n))

    def test_exact_distribution_for_larger_samples_is_a_symmetric_distribution(self):
        counts = stats.mann_whitney_orderings(20, 30)
        self.assertEqual(sum(counts), math.comb(50, 20))
        self.assertEqual(counts, counts[::-1])

    def test_identical_samples_are_not_different(self):
        self.assertEqual(stats.mann_whitney_u([3, 3, 3], [3, 3])[1], 1.0)
        self.assertGreater(stats.mann_whitney_u([1, 2, 3], [1, 2, 3])[1], 0.99)

    def test_empty_sample_gives_nan(self):
        self.assertTrue(math.isnan(stats.mann_whitney_u([], [1, 2])[1]))
        self.assertTrue(math.isnan(stats.mann_whitney_u([1, None], [float("nan")])[1]))


class Describe(unittest.TestCase):
    def test_ignores_missing_values(self):
        d = stats.describe([1.0, None, 2.0, float("nan"), 4.0])
        self.assertEqual(d["n"], 3)
        self.assertAlmostEqual(d["mean"], 7.0 / 3.0)
        self.assertAlmostEqual(d["sd"], math.sqrt(((1 - 7 / 3) ** 2 + (2 - 7 / 3) ** 2
                                                    + (4 - 7 / 3) ** 2) / 2))
        self.assertEqual((d["median"], d["min"], d["max"]), (2.0, 1.0, 4.0))

    def test_even_count_median(self):
        self.assertEqual(stats.describe([4, 1, 3, 2])["median"], 2.5)

    def test_one_value_has_no_sd_and_none_has_nothing(self):
        d = stats.describe([5])
        self.assertEqual((d["n"], d["mean"], d["median"]), (1, 5.0, 5.0))
        self.assertTrue(math.isnan(d["sd"]))
        empty = stats.describe([None])
        self.assertEqual(empty["n"], 0)
        self.assertTrue(all(math.isnan(empty[k]) for k in ("mean", "sd", "median", "min", "max")))


if __name__ == "__main__":
    unittest.main()
