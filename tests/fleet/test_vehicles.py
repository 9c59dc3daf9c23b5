"""Vehicle parameters and their YAML loader: defaults, payload, and clear errors."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from fleet.errors import InputFileError
from fleet.vehicles import load_vehicle, load_vehicles
from planner.errors import VehicleError
from planner.vehicle.parameters import Vehicle, rbk


def test_rbk_defaults_are_the_papers_robot() -> None:
    v = rbk()
    assert (v.mass_kg, v.length_m, v.width_m, v.wheelbase_m) == (690.0, 2.66, 1.23, 1.65)
    assert (v.cg_to_front_axle_m, v.cg_to_rear_axle_m, v.cg_height_m) == (1.10, 0.55, 0.50)
    assert v.max_speed_mps == pytest.approx(32 / 3.6, rel=1e-3)
    # The motor curve switches from constant force to constant power at 3300 / 1361 = 2.42 m/s.
    assert v.base_speed_mps == pytest.approx(2.42, abs=0.005)
    assert v.max_drive_force(1.0) == pytest.approx(1361.0)
    assert v.max_drive_force(5.0) == pytest.approx(660.0)


def test_payload_scales_mass_and_inertia() -> None:
    v = rbk().with_payload(345.0)
    assert v.total_mass_kg == pytest.approx(1035.0)
    assert v.total_yaw_inertia_kgm2 == pytest.approx(494.0 * 1.5)


def test_critical_speed_matches_model_md() -> None:
    # docs/model.md: sqrt(L^2 C / (m (La - Lb))) is about 14.7 m/s for the empty RBK.
    expected = math.sqrt(1.65**2 * 30000 / (690 * 0.55))
    assert rbk().critical_speed_mps == pytest.approx(expected)
    assert 14.0 < expected < 15.0


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"payload_kg": 501.0}, "payload_kg"),
        ({"mass_kg": -1.0}, "mass_kg: must be positive"),
        ({"mass_kg": float("nan")}, "mass_kg: must be finite"),
        ({"wheelbase_m": 2.0}, "wheelbase_m"),
        ({"brake_share_front": 1.5}, "brake_share_front"),
    ],
)
def test_bad_parameters_are_named(changes: dict[str, float], fragment: str) -> None:
    with pytest.raises(VehicleError, match=fragment):
        Vehicle(**changes)  # type: ignore[arg-type]


def test_unknown_key_in_yaml_names_file_and_key(tmp_path: Path) -> None:
    path = tmp_path / "v.yaml"
    path.write_text("vehicles:\n  fast:\n    top_speed: 9\n", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"v\.yaml: vehicles\.fast: top_speed: unknown"):
        load_vehicles(path)


def test_negative_mass_in_yaml(tmp_path: Path) -> None:
    path = tmp_path / "v.yaml"
    path.write_text("vehicles:\n  light:\n    mass_kg: -5\n", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"vehicles\.light: mass_kg: must be positive"):
        load_vehicles(path)


def test_unknown_vehicle_name_lists_known_ones() -> None:
    with pytest.raises(InputFileError, match=r"vehicles\.nope: unknown vehicle \(known: rbk"):
        load_vehicle("nope")


def test_shipped_file_and_file_name_form(tmp_path: Path) -> None:
    assert load_vehicle(None) == rbk()
    path = tmp_path / "v.yaml"
    path.write_text("vehicles:\n  slow:\n    max_speed_mps: 2.0\n", encoding="utf-8")
    slow = load_vehicle(f"{path}:slow")
    assert slow.max_speed_mps == 2.0 and slow.name == "slow" and slow.mass_kg == 690.0
