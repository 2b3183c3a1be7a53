"""Cerebellum observation features: the paper's point encoding, the beta guard, sector merging."""

import math

import numpy as np
import pytest
import torch

from navcore.cerebellum.features import (
    BETA_MAX,
    DENOM_MIN,
    GOAL_RANGE,
    N_SECTORS,
    NO_POINT_RANGE,
    action_to_velocity,
    fill_missing,
    merge_beam_pairs,
    point_features,
    sector_points,
    state_vector,
)
from navcore.cerebellum.policy import NetConfig, PointEncoder


def test_point_encoding_matches_the_paper():
    # a point 2 m straight ahead and one 1 m to the left, body 0.3 / 0.2 / W 0.5
    phi = np.array([0.0, math.pi / 2])
    d = np.array([2.0, 1.0])
    f = point_features(phi, d, np.array([0.3, 0.2, 0.25]), beta=0.1)
    assert f.shape == (2, 6)
    np.testing.assert_allclose(f[0], [0.0, 1.0, 1 / 1.9, 0.3, 0.2, 0.25], atol=1e-12)
    np.testing.assert_allclose(f[1], [1.0, 0.0, 1 / 0.9, 0.3, 0.2, 0.25], atol=1e-12)


def test_beta_guard_keeps_denominator_positive_for_points_inside_the_body():
    d = np.array([0.0, 0.01, BETA_MAX, BETA_MAX + 0.01])
    inv = point_features(np.zeros(4), d, np.array([0.3, 0.3, 0.2]), beta=BETA_MAX)[:, 2]
    assert np.isfinite(inv).all() and (inv > 0).all()
    assert inv.max() == pytest.approx(1 / DENOM_MIN)


def test_trainable_beta_stays_in_range_and_gradients_stay_finite():
    enc = PointEncoder(NetConfig())
    for raw in (-50.0, 0.0, 50.0):
        with torch.no_grad():
            enc.beta_raw.fill_(raw)
        assert 0.0 <= float(enc.beta.detach()) <= BETA_MAX + 1e-6
        phi = torch.zeros(1, 3)
        d = torch.tensor([[0.0, 0.05, 3.0]])  # touching, inside, far
        out = enc(phi, d, torch.tensor([[0.3, 0.3, 0.2]]))
        out.sum().backward()
        assert torch.isfinite(out).all()
        assert torch.isfinite(enc.beta_raw.grad).all()
        enc.zero_grad()


def test_sector_points_keeps_nearest_per_sector_for_any_count():
    ang = np.linspace(-math.pi, math.pi, 720, endpoint=False)
    r = np.full(720, 5.0)
    r[0] = 1.0  # one near return in the first sector
    pts = np.stack([r * np.cos(ang), r * np.sin(ang)], 1)
    phi, d = sector_points(pts)
    assert len(phi) == N_SECTORS
    assert d.min() == pytest.approx(1.0)
    # shuffling the scan changes nothing
    perm = np.random.default_rng(0).permutation(720)
    phi2, d2 = sector_points(pts[perm])
    np.testing.assert_allclose(np.sort(d), np.sort(d2))


def test_empty_scan_is_one_far_point():
    for pts in (None, np.zeros((0, 2)), np.full((3, 2), np.inf)):
        phi, d = sector_points(pts)
        assert d.tolist() == [NO_POINT_RANGE]


def test_fill_missing_duplicates_a_real_point_and_handles_empty_rows():
    phi = np.tile(np.linspace(-3, 3, 4), (2, 1))
    d = np.array([[np.inf, 2.0, 1.0, np.inf], [np.inf] * 4])
    p2, d2 = fill_missing(phi, d)
    assert d2[0].tolist() == [1.0, 2.0, 1.0, 1.0]
    assert d2[1].tolist() == [NO_POINT_RANGE] * 4


def test_training_merge_equals_sector_points():
    ang = np.linspace(-math.pi, math.pi, 180, endpoint=False) + math.pi / 180
    r = np.random.default_rng(1).uniform(0.5, 6.0, 180)
    phi, d = merge_beam_pairs(ang, r[None])
    p_ref, d_ref = sector_points(np.stack([r * np.cos(ang), r * np.sin(ang)], 1))
    np.testing.assert_allclose(np.sort(d[0]), np.sort(d_ref))


def test_state_vector_layout():
    s = state_vector(np.array([0.0, 20.0]), np.array([0.3, -0.5]), np.array([0.6, 1.0, 1.0, 2.0]), np.array([0.35, 0.3, 0.2]))
    assert s.shape == (12,)
    assert s[0] == pytest.approx(1.0)  # clipped at GOAL_RANGE
    assert GOAL_RANGE > 0
    assert s[1] == pytest.approx(1.0) and s[2] == pytest.approx(0.0, abs=1e-12)  # goal to the left
    np.testing.assert_allclose(s[3:5], [0.5, -0.5])
    np.testing.assert_allclose(s[5:], [0.6, 1.0, 1.0, 2.0, 0.35, 0.3, 0.2])


def test_action_scaling_into_body_limits():
    lim = np.array([0.8, 1.5, 1.0, 2.0])
    np.testing.assert_allclose(action_to_velocity(np.array([-1.0, -1.0]), lim), [0.0, -1.5])
    np.testing.assert_allclose(action_to_velocity(np.array([1.0, 1.0]), lim), [0.8, 1.5])
    np.testing.assert_allclose(action_to_velocity(np.array([0.0, 0.0]), lim), [0.4, 0.0])
    np.testing.assert_allclose(action_to_velocity(np.array([7.0, -9.0]), lim), [0.8, -1.5])  # clipped
    # a squashed output close to -1 is a stop, not a creep into the obstacle ahead
    np.testing.assert_allclose(action_to_velocity(np.array([-0.92, 0.0]), lim), [0.0, 0.0])
    assert action_to_velocity(np.array([-0.85, 0.0]), lim)[0] > 0.0
