"""Reference CEP50 values for rangefit's solve::uncertainty tests.

CEP50 of a zero-mean bivariate normal with principal sigmas (a, b): the radius R
with P(x²+y² ≤ R²) = 0.5. Computed here independently of rangefit's polar
formula, as the CDF of a weighted sum of chi-square(1) variables
(a² X₁ + b² X₂) evaluated by scipy's numerical integration over the disk.
Run: python3 tests/ref_uncertainty.py > tests/data/cep_ref.txt
"""
import numpy as np
from scipy import integrate, optimize, stats

def prob_inside(r, a, b):
    # integrate over x in [-r, r] the probability of |y| <= sqrt(r² - x²)
    f = lambda x: stats.norm.pdf(x, scale=a) * (2 * stats.norm.cdf(np.sqrt(max(r*r - x*x, 0.0)), scale=b) - 1)
    val, _ = integrate.quad(f, -r, r, epsabs=1e-13, epsrel=1e-12, limit=200)
    return val

for a, b in [(1.0, 0.5), (1.0, 1.0), (3.0, 0.2), (2.0, 1.5)]:
    r = optimize.brentq(lambda r: prob_inside(r, a, b) - 0.5, 1e-6, 10 * a, xtol=1e-14)
    print(f"{a} {b} {r:.12f}")
