import numpy as np

from reach.shared.body import arm, features


def test_layout_is_named_grouped_and_ranged():
    assert features.DIM == 23 and len(set(features.NAMES)) == 23
    groups = [f.group for f in features.FEATURES]
    assert groups.count("motor") == 10 and groups.count("proprioception") == 10 and groups.count("vision") == 3
    assert all(f.lo < f.hi for f in features.FEATURES)
    assert features.NAMES[features.CMD_Q][0] == "cmd_q_j0" and features.NAMES[features.VISION] == ("hand_x", "hand_y", "hand_z")
    np.testing.assert_allclose(features.LO[features.Q], arm.LIMITS[:5, 0])


def test_assemble_orders_the_parts():
    T = 4
    parts = [np.full((T, 5), i, float) for i in range(4)] + [np.full((T, 3), 4.0)]
    a = features.assemble(*parts)
    assert a.shape == (T, 23)
    for i, sl in enumerate((features.CMD_Q, features.CMD_QD, features.Q, features.QD, features.VISION)):
        assert np.all(a[:, sl] == i)


def test_head_frame_roundtrip():
    p = np.random.default_rng(0).normal(size=(10, 3))
    np.testing.assert_allclose(arm.head_to_chest(arm.chest_to_head(p)), p, atol=1e-12)
    R = arm.head_rotation()
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
