"""Small-sample statistics for the experiment report, in pure Python (no numpy, no scipy).

- Wilson score interval for a binomial proportion (Wilson 1927; recommended by
  Agresti & Coull 1998 and Brown, Cai & DasGupta 2001).
- Fisher's exact test on a 2x2 table, two-sided by summing the hypergeometric probabilities
  not larger than the observed one (Fisher 1935; the rule and its 1e-7 relative tolerance
  are R's fisher.test and scipy.stats.fisher_exact).
- Mann-Whitney U test (Mann & Whitney 1947): the exact null distribution of U, read off the
  Gaussian binomial coefficient [m+n choose m]_q whose q^u coefficient counts the orderings
  with U = u (Andrews, The Theory of Partitions, 1976, ch. 3); otherwise the normal
  approximation with the tie-corrected variance and a continuity correction (Lehmann,
  Nonparametrics, 1975, sec. 1.4), as scipy.stats.mannwhitneyu(method="asymptotic").
- describe(): n, mean, sample standard deviation, median, min, max of the values present.
"""
import math

Z_95 = 1.959963984540054
FISHER_RELATIVE_TOLERANCE = 1e-7
EXACT_MANN_WHITNEY_MAX_SMALLER_SAMPLE = 20


def _present(values):
    """The values that are neither None nor nan, as floats."""
    out = []
    for value in values:
        if value is None:
            continue
        value = float(value)
        if not math.isnan(value):
            out.append(value)
    return out


def wilson_interval(successes, n, z=Z_95):
    """(lo, hi) of the Wilson score interval for successes out of n; (0, 1) when n == 0."""
    if n < 0 or successes < 0 or successes > n:
        raise ValueError("wilson_interval: need 0 <= successes <= n, got %r of %r"
                         % (successes, n))
    if n == 0:
        return (0.0, 1.0)
    proportion = successes / n
    z2 = z * z
    denominator = 1.0 + z2 / n
    centre = (proportion + z2 / (2.0 * n)) / denominator
    half_width = (z / denominator) * math.sqrt(proportion * (1.0 - proportion) / n
                                               + z2 / (4.0 * n * n))
    lo = 0.0 if successes == 0 else max(0.0, centre - half_width)
    hi = 1.0 if successes == n else min(1.0, centre + half_width)
    return (lo, hi)


def fisher_exact(a, b, c, d):
    """Two-sided p of Fisher's exact test for the 2x2 table [[a, b], [c, d]]."""
    if min(a, b, c, d) < 0:
        raise ValueError("fisher_exact: negative count in [[%r, %r], [%r, %r]]" % (a, b, c, d))
    row1, row2, col1 = a + b, c + d, a + c
    total = row1 + row2
    if total == 0:
        return 1.0
    lowest, highest = max(0, col1 - row2), min(row1, col1)
    ways = {k: math.comb(row1, k) * math.comb(row2, col1 - k) for k in range(lowest, highest + 1)}
    all_ways = math.comb(total, col1)
    observed = ways[a]
    threshold = observed * (1.0 + FISHER_RELATIVE_TOLERANCE)
    as_extreme = sum(w for w in ways.values() if w <= threshold)
    return min(1.0, as_extreme / all_ways)


def _midranks(values):
    """Ranks 1..n of values, ties sharing the mean of their ranks; and the tie group sizes."""
    order = sorted(range(len(values)), key=lambda i: values[i])
    ranks = [0.0] * len(values)
    tie_sizes = []
    start = 0
    while start < len(order):
        end = start
        while end + 1 < len(order) and values[order[end + 1]] == values[order[start]]:
            end += 1
        shared_rank = (start + end) / 2.0 + 1.0
        for position in range(start, end + 1):
            ranks[order[position]] = shared_rank
        tie_sizes.append(end - start + 1)
        start = end + 1
    return ranks, tie_sizes


def mann_whitney_orderings(m, n):
    """counts[u] = how many of the C(m+n, m) orderings of m x's and n y's have U = u."""
    degree = m * n
    counts = [0] * (degree + 1)
    counts[0] = 1
    for i in range(1, min(m, n) + 1):
        step_up = max(m, n) + i
        for u in range(degree, step_up - 1, -1):
            counts[u] -= counts[u - step_up]
        for u in range(i, degree + 1):
            counts[u] += counts[u - i]
    return counts


def _exact_two_sided_p(u_statistic, m, n):
    counts = mann_whitney_orderings(m, n)
    u_large = max(u_statistic, m * n - u_statistic)
    at_least = sum(counts[int(math.ceil(u_large - 1e-9)):])
    return min(1.0, 2.0 * at_least / math.comb(m + n, m))


def _normal_sf(z):
    return 0.5 * math.erfc(z / math.sqrt(2.0))


def mann_whitney_u(x, y):
    """(U of x, two-sided p) of the Mann-Whitney U test; p is nan when a sample is empty.

    U of x counts the pairs (xi, yj) with xi > yj, ties counting one half. The p-value is
    exact when there are no ties and the smaller sample has at most 20 values, else from
    the normal approximation with tie and continuity corrections.
    """
    x, y = _present(x), _present(y)
    m, n = len(x), len(y)
    if m == 0 or n == 0:
        return (float("nan"), float("nan"))
    ranks, tie_sizes = _midranks(x + y)
    u_statistic = sum(ranks[:m]) - m * (m + 1) / 2.0
    has_ties = any(size > 1 for size in tie_sizes)
    if not has_ties and min(m, n) <= EXACT_MANN_WHITNEY_MAX_SMALLER_SAMPLE:
        return (u_statistic, _exact_two_sided_p(u_statistic, m, n))
    total = m + n
    tie_term = sum(t ** 3 - t for t in tie_sizes) / (total * (total - 1.0))
    variance = m * n / 12.0 * ((total + 1.0) - tie_term)
    if variance <= 0.0:
        return (u_statistic, 1.0)
    mean = m * n / 2.0
    z = (max(u_statistic, m * n - u_statistic) - mean - 0.5) / math.sqrt(variance)
    return (u_statistic, min(1.0, 2.0 * _normal_sf(z)))


def median(values):
    values = sorted(_present(values))
    if not values:
        return float("nan")
    middle = len(values) // 2
    if len(values) % 2:
        return values[middle]
    return 0.5 * (values[middle - 1] + values[middle])


def describe(values):
    """dict(n, mean, sd, median, min, max) of the values that are not None or nan.

    sd is the sample standard deviation (n - 1); nan when fewer than two values.
    """
    values = _present(values)
    count = len(values)
    nan = float("nan")
    if count == 0:
        return dict(n=0, mean=nan, sd=nan, median=nan, min=nan, max=nan)
    mean = math.fsum(values) / count
    sd = math.sqrt(math.fsum((v - mean) ** 2 for v in values) / (count - 1)) if count > 1 else nan
    return dict(n=count, mean=mean, sd=sd, median=median(values), min=min(values),
                max=max(values))
