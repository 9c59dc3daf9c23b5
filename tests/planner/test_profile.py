"""The forward-backward speed profile against closed forms.

Straight line: bang-bang with the constant accelerations worked out here by hand from
docs/model.md's
axle forces (the motor force limit, rear-wheel drive, braking split per axle with load transfer).
Circle of radius R: the cornering speed at which the rear axle's friction circle, holding the
steady lateral force and the rolling resistance, is used up.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from planner.timing.profile import speed_profile, straight_profile
from planner.vehicle import GRAVITY_MPS2 as G
from planner.vehicle import rbk


def test_straight_line_is_the_bang_bang_profile() -> None:
    # A motor without a power limit: constant drive force, so constant accelerations.
    v = replace(rbk(), drive_power_w=1e9, max_speed_mps=4.0)
    m, mu, mur = v.total_mass_kg, v.friction_coefficient, v.rolling_resistance_coefficient
    la, lb, wb, h = v.cg_to_front_axle_m, v.cg_to_rear_axle_m, v.wheelbase_m, v.cg_height_m
    acc = min(v.max_drive_force_n / m - mur * G, (mu * la * G / wb - mur * G) / (1 - mu * h / wb))
    # Braking at d: the front axle carries share·m·d − μ_r F_zF of it, F_zF = m (L_b g + d h)/L,
    # and |F_x| ≤ μ F_z: 0.6 d ≤ (μ + μ_r)(L_b g + d h)/L; the rear likewise with 0.4, L_a, −h.
    s = v.brake_share_front
    front = (mu + mur) * lb * G / wb / (s - (mu + mur) * h / wb)
    rear = (mu + mur) * la * G / wb / ((1 - s) + (mu + mur) * h / wb)
    dec = min(front, rear)
    for length in (3.0, 10.0, 40.0):
        vmax = v.max_speed_mps
        peak = math.sqrt(2 * length * acc * dec / (acc + dec))
        if peak <= vmax:
            expected = peak / acc + peak / dec
        else:
            cruise = length - vmax**2 / (2 * acc) - vmax**2 / (2 * dec)
            expected = vmax / acc + vmax / dec + cruise / vmax
        prof = straight_profile(length, v, step_m=0.002)
        assert prof.total_time_s == pytest.approx(expected, rel=2e-3), length
        assert prof.speed_mps[0] == prof.speed_mps[-1] == 0.0
        assert np.max(prof.speed_mps) == pytest.approx(min(peak, vmax), rel=1e-3)


def test_circle_is_driven_at_the_friction_limited_speed() -> None:
    v = rbk()
    mu, mur = v.friction_coefficient, v.rolling_resistance_coefficient
    la, wb = v.cg_to_front_axle_m, v.wheelbase_m
    for radius in (5.0, 10.0, 20.0):
        # Rear axle at a = 0: (μ_r m g)² + (m V²/R · L_a/L)² = (μ m g L_a/L)²; the front axle
        # (V² ≤ μ g R) leaves more room. Half a lap of 60 m at least, so the speed settles.
        rear = math.sqrt(radius * wb / la * math.sqrt((mu * G * la / wb) ** 2 - (mur * G) ** 2))
        expected = min(rear, math.sqrt(mu * G * radius), v.max_speed_mps)
        arc = np.linspace(0.0, 200.0, 20001)
        prof = speed_profile(arc, np.full(arc.size, 1.0 / radius), v)
        middle = prof.speed_mps[(arc > 80.0) & (arc < 120.0)]
        assert middle == pytest.approx(expected, rel=1e-9), radius
        assert np.all(prof.speed_mps <= expected * (1 + 1e-12))


def test_heavier_payload_is_never_faster() -> None:
    arc = np.linspace(0.0, 30.0, 601)
    kappa = np.where((arc > 10) & (arc < 20), 0.15, 0.0)
    empty = speed_profile(arc, kappa, rbk())
    loaded = speed_profile(arc, kappa, rbk().with_payload(500.0))
    assert loaded.total_time_s >= empty.total_time_s
    assert loaded.time_at(np.array([30.0]))[0] == pytest.approx(loaded.total_time_s)
