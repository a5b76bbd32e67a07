"""The minimum-jerk profile: one polynomial, two evaluation orders that agree to round-off."""

import numpy as np

from reach.shared.body import min_jerk


def test_profile_ends_at_rest_and_both_orders_agree():
    tau = np.linspace(0.0, 1.0, 401)
    s, ds = min_jerk.profile(tau)
    se, dse = min_jerk.profile_expanded(tau)
    assert s[0] == 0.0 and s[-1] == 1.0 and ds[0] == 0.0 and ds[-1] == 0.0
    np.testing.assert_allclose(se, s, atol=1e-14)
    np.testing.assert_allclose(dse, ds, atol=1e-13)
    np.testing.assert_allclose(np.gradient(s, tau), ds, atol=1e-3)


def test_each_order_is_the_expression_it_replaced_bit_for_bit():
    tau = np.linspace(0.0, 1.0, 257)
    s, ds = min_jerk.profile(tau)
    assert np.array_equal(s, tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2))
    assert np.array_equal(ds, 30.0 * tau**2 * (1.0 - tau) ** 2)
    se, dse = min_jerk.profile_expanded(tau)
    assert np.array_equal(se, 10 * tau**3 - 15 * tau**4 + 6 * tau**5)
    assert np.array_equal(dse / 2.0, (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / 2.0)
