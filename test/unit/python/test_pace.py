"""whereami_tools.pace: WHEREAMI_TIME_SCALE, as the world node reads it."""
import unittest

from whereami_tools import pace


class TimeScaleTest(unittest.TestCase):
    def test_unset_or_empty_is_one(self):
        self.assertEqual(pace.time_scale({}), 1.0)
        self.assertEqual(pace.time_scale({pace.VARIABLE: ""}), 1.0)

    def test_a_scale_slows_the_wall_clock_limits(self):
        env = {pace.VARIABLE: "0.4"}
        self.assertAlmostEqual(pace.time_scale(env), 0.4)
        self.assertAlmostEqual(pace.wall(60.0, env), 150.0)
        self.assertEqual(pace.wall(60.0, {}), 60.0)

    def test_bad_values_name_the_variable(self):
        for text in ("0", "-0.5", "1.5", "nan", "inf", "fast", "0.5x"):
            with self.assertRaises(ValueError) as ctx:
                pace.time_scale({pace.VARIABLE: text})
            self.assertIn(pace.VARIABLE, str(ctx.exception))


if __name__ == "__main__":
    unittest.main()
