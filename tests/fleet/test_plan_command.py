"""`fleet plan` end to end: the trajectory JSON re-checked by an independent computation.

The re-computation below works only from the JSON (coefficients and vehicle parameters) with its own
polynomial evaluation and a per-sample ``numpy.linalg.solve`` of the single-track balance, so it
shares no code with ``planner.vehicle.dynamics`` or ``planner.timing.feasibility``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fleet.cli import main

G = 9.81
CREEP = 0.2


def _poly_derivatives(c: list[float], tau: np.ndarray) -> list[np.ndarray]:
    p = np.polynomial.Polynomial(c)
    return [p.deriv(k)(tau) if k else p(tau) for k in range(4)]


def _samples(doc: dict[str, Any], spacing_m: float = 0.01) -> dict[str, np.ndarray]:
    """Dense samples of position derivatives over every interval, ends included."""
    cols: dict[str, list[np.ndarray]] = {k: [] for k in ("x", "y")}
    for iv in doc["intervals"]:
        duration = iv["duration"]
        probe = np.linspace(0.0, duration, 4001)
        vx = _poly_derivatives(iv["x"], probe)[1]
        vy = _poly_derivatives(iv["y"], probe)[1]
        vmax = float(np.max(np.hypot(vx, vy))) * 1.05 + 1e-9
        n = max(3, math.ceil(vmax * duration / spacing_m) + 1)
        tau = np.linspace(0.0, duration, n)
        cols["x"].append(np.array(_poly_derivatives(iv["x"], tau)))
        cols["y"].append(np.array(_poly_derivatives(iv["y"], tau)))
    return {k: np.concatenate(v, axis=1) for k, v in cols.items()}


def independent_limit_uses(doc: dict[str, Any]) -> dict[str, float]:
    """Worst use of each limit (1.0 = at the limit), from docs/model.md's equations."""
    veh = doc["vehicle"]
    m = veh["mass_kg"] + doc["payload_kg"]
    iz = veh["yaw_inertia_kgm2"] * m / veh["mass_kg"]
    la, lb, length = veh["cg_to_front_axle_m"], veh["cg_to_rear_axle_m"], veh["wheelbase_m"]
    c, h = veh["cornering_stiffness_n_per_rad"], veh["cg_height_m"]
    mu, mur = veh["friction_coefficient"], veh["rolling_resistance_coefficient"]
    s = _samples(doc)
    (_x, dx, ddx, dddx), (_y, dy, ddy, dddy) = s["x"], s["y"]
    v2 = dx**2 + dy**2
    v = np.sqrt(v2)
    moving = v >= CREEP
    theta = np.arctan2(dy, dx)
    # At a standstill the direction of travel is that of the acceleration when leaving and the
    # opposite of it when arriving (docs/model.md's direction form); velocity there is rounding
    # noise.
    still = v < 1e-6
    leaving = np.arange(v.size) < v.size // 2
    theta = np.where(still & leaving, np.arctan2(ddy, ddx), theta)
    theta = np.where(still & ~leaving, np.arctan2(-ddy, -ddx), theta)
    cross = dx * ddy - dy * ddx
    safe_v2 = np.where(moving, v2, 1.0)
    omega = np.where(moving, cross / safe_v2, 0.0)
    dcross = dx * dddy - dy * dddx
    dv2 = 2 * (dx * ddx + dy * ddy)
    omega_dot = np.where(moving, (dcross * safe_v2 - cross * dv2) / safe_v2**2, 0.0)
    a_t = ddx * np.cos(theta) + ddy * np.sin(theta)
    a_n = -ddx * np.sin(theta) + ddy * np.cos(theta)
    beta = np.zeros_like(v)
    delta = np.zeros_like(v)
    for i in np.flatnonzero(moving):
        # unknowns (beta, delta): lateral and yaw balance with linear tires
        w_v = omega[i] / v[i]
        a = np.array([[-2 * c - m * a_t[i], c], [(lb - la) * c, la * c]])
        rhs = np.array(
            [
                m * a_n[i] + c * la * w_v - c * lb * w_v,
                iz * omega_dot[i] + c * (la**2 + lb**2) * w_v,
            ]
        )
        beta[i], delta[i] = np.linalg.solve(a, rhs)
    safe_v = np.where(moving, v, 1.0)
    fyf = np.where(moving, c * (delta - beta - la * omega / safe_v), 0.0)
    fyr = np.where(moving, c * (-beta + lb * omega / safe_v), 0.0)
    psi = theta - beta
    a_x = ddx * np.cos(psi) + ddy * np.sin(psi)
    fzf = m / length * (lb * G - a_x * h)
    fzr = m / length * (la * G + a_x * h)
    accel = a_x > 0
    fxf = np.where(accel, 0.0, veh["brake_share_front"] * m * a_x + mur * fzf)
    fxr = np.where(
        accel, m * a_x + mur * (fzf + fzr), (1 - veh["brake_share_front"]) * m * a_x + mur * fzr
    )
    drive_limit = np.minimum(veh["max_drive_force_n"], veh["drive_power_w"] / np.maximum(v, 1e-9))
    return {
        "speed": float(np.max(v) / veh["max_speed_mps"]),
        "steering": float(np.max(np.abs(delta)) / veh["max_steering_angle_rad"]),
        "drive": float(np.max(fxr / drive_limit)),
        "friction_front": float(np.max(np.hypot(fxf, fyf) / (mu * fzf))),
        "friction_rear": float(np.max(np.hypot(fxr, fyr) / (mu * fzr))),
    }


def _run_plan(tmp_path: Path, *extra: str) -> tuple[int, dict[str, Any]]:
    out = tmp_path / "plan.json"
    code = main(["plan", *extra, "--json", str(out), "--html", str(tmp_path / "plan.html")])
    doc = json.loads(out.read_text()) if out.exists() else {}
    return code, doc


@pytest.mark.parametrize("payload", [0.0, 400.0])
def test_plan_json_meets_every_limit_under_independent_recomputation(
    tmp_path: Path, payload: float
) -> None:
    code, doc = _run_plan(
        tmp_path,
        "--start", "81.5,21.7,3.14",
        "--via", "72,22.5",
        "--via", "66,40",
        "--goal", "70,64.4",
        "--payload", str(payload),
    )  # fmt: skip
    assert code == 0
    assert doc["format"] == "agv-trajectory/1" and doc["status"] == "ok"
    assert doc["payload_kg"] == payload and doc["vehicle"]["payload_kg"] == payload
    assert doc["vehicle"]["mass_kg"] == 690.0 and "friction_coefficient" in doc["vehicle"]
    uses = independent_limit_uses(doc)
    assert all(u <= 1.01 for u in uses.values()), uses
    # the minimum-time optimum presses against at least one limit
    assert max(uses.values()) > 0.97, uses
    ivs = doc["intervals"]
    assert doc["total_time"] == pytest.approx(sum(iv["duration"] for iv in ivs))
    # rest to rest
    assert ivs[0]["x"][1] == pytest.approx(0.0, abs=1e-9)
    end = [_poly_derivatives(ivs[-1][k], np.array([ivs[-1]["duration"]]))[1][0] for k in "xy"]
    assert np.hypot(*end) == pytest.approx(0.0, abs=1e-6)
    # C2 continuity at every knot, and the passing points are met
    for j in range(len(ivs) - 1):
        for k in "xy":
            left = _poly_derivatives(ivs[j][k], np.array([ivs[j]["duration"]]))
            right = _poly_derivatives(ivs[j + 1][k], np.array([0.0]))
            for order in range(3):
                assert left[order][0] == pytest.approx(right[order][0], abs=1e-6)
    np.testing.assert_allclose(doc["passing_points"][1], [72, 22.5], atol=1e-9)
    # initial heading: the first acceleration 2 d points along theta = 3.14
    d = np.array([ivs[0]["x"][2], ivs[0]["y"][2]])
    assert d @ [math.cos(3.14), math.sin(3.14)] > 0
    assert abs(d[0] * math.sin(3.14) - d[1] * math.cos(3.14)) / np.linalg.norm(d) < 1e-3
    html = (tmp_path / "plan.html").read_text()
    assert "plotly" in html.lower() and len(html) > 100_000


def test_heavier_payload_is_slower_where_the_drive_binds(tmp_path: Path) -> None:
    args = ("--start", "81.5,21.7,3.14", "--via", "72,22.5", "--via", "66,40", "--goal", "70,64.4")
    code_light, light = _run_plan(tmp_path, *args)
    code_heavy, heavy = _run_plan(tmp_path, *args, "--payload", "500")
    assert code_light == code_heavy == 0
    assert "drive" in light["active_constraints"]
    assert heavy["total_time"] > light["total_time"] * 1.01


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (("--start", "0,0,0", "--via", "0,0", "--goal", "10,0"), "coincide"),
        (("--start", "0,0,0", "--goal", "10,0", "--payload", "900"), "max_payload_kg"),
        (("--start", "0,0,0", "--goal", "10,0", "--vehicle", "nope"), "unknown vehicle"),
    ],
)
def test_bad_input_is_a_clear_error_without_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: tuple[str, ...], fragment: str
) -> None:
    code, doc = _run_plan(tmp_path, *extra)
    err = capsys.readouterr().err
    assert code == 2 and doc == {}
    assert fragment in err and "Traceback" not in err


def test_layout_route_lists_the_zones_it_meets(tmp_path: Path) -> None:
    """A straight corridor crossed by one zone, beside another: the JSON names only the first,
    the route keeps its limit (recomputed from the JSON's coefficients), the page draws it."""
    import yaml

    layout = {
        "name": "corridor",
        "bounds": [0, 0, 40, 12],
        "zones": [
            {
                "name": "crossing",
                "max_speed_mps": 1.5,
                "polygon": [[18, 0], [21, 0], [21, 12], [18, 12]],
            },
            {"name": "far", "max_speed_mps": 0.5, "circle": {"center": [30, 11], "radius": 0.5}},
        ],
        "stations": [
            {"name": "A", "pose": [3, 6, 0.0], "kind": "waypoint"},
            {"name": "B", "pose": [37, 6, 0.0], "kind": "waypoint"},
        ],
    }
    (tmp_path / "layout.yaml").write_text(yaml.safe_dump(layout))
    code, doc = _run_plan(
        tmp_path, "--layout", str(tmp_path / "layout.yaml"), "--from", "A", "--to", "B"
    )
    assert code == 0
    assert doc["zones"] == [{"name": "crossing", "max_speed_mps": 1.5}]
    s = _samples(doc)
    x, speed = s["x"][0], np.hypot(s["x"][1], s["y"][1])
    vehicle = doc["vehicle"]
    front = vehicle["length_m"] - vehicle["cg_to_rear_end_m"]
    inside = (x >= 18 - front) & (x <= 21 + vehicle["cg_to_rear_end_m"])
    assert speed[inside].max() <= 1.5 * 1.01
    assert "zone limit" in (tmp_path / "plan.html").read_text()
