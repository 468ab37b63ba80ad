"""The car as the schedule design sees it: torque converter locked, level road (paper eq. 9-15).

With the converter locked (speed ratio 1, torque ratio 1) the engine turns at the gearbox input
speed, so a gear fixes the engine speed at every vehicle speed (eq. 15) and the pedal fixes the
brake torque from the map. Everything that turns at engine speed -- engine flywheel J_e,
converter impeller J_p and turbine/gearbox input J_in -- is reflected to the wheels through the
gear ratio in the rotating-mass factor delta_n of eq. (14).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orchestrator.schedules.engine_maps import EngineMaps, engine_maps_from_spec
from orchestrator.vehicles import VehicleSpec


@dataclass(frozen=True, eq=False)
class LockedDriveline:
    """Gear ratios, efficiencies, inertias and road loads of a car, SI.

    ``efficiency`` is R_etaT of eq. (13)-(14): gearbox x final drive. ``rotating_inertia``
    (kg m2) is J_e + J_p + J_in. Road load on level road: ``road_load_constant`` (N, rolling
    c_r m g of eq. 10 plus coast-down F0) + ``road_load_linear`` (N s/m, F1) * v +
    ``road_load_quadratic`` (N s2/m2, aero 0.5 rho A c_d of eq. 9 plus F2) * v^2.
    """

    engine: EngineMaps
    gear_ratios: np.ndarray
    final_drive: float
    efficiency: float
    mass: float
    wheel_radius: float
    wheel_inertia: float
    rotating_inertia: float
    road_load_constant: float
    road_load_linear: float
    road_load_quadratic: float

    @classmethod
    def from_spec(cls, spec: VehicleSpec, engine: EngineMaps | None = None) -> LockedDriveline:
        """The car of ``spec``; ``engine`` replaces the spec's maps (e.g. probed from an FMU)."""
        get = spec.get
        mass = float(get("body.mass_kg"))
        return cls(
            engine=engine or engine_maps_from_spec(spec),
            gear_ratios=spec.gear_ratios,
            final_drive=float(get("final_drive.ratio")),
            efficiency=float(get("gearbox.efficiency")) * float(get("final_drive.efficiency")),
            mass=mass,
            wheel_radius=float(get("body.wheel_radius_m")),
            wheel_inertia=float(get("body.wheel_inertia_kg_m2")),
            rotating_inertia=float(get("engine.inertia_kg_m2")) + float(get("engine.impeller_inertia_kg_m2"))
            + float(get("gearbox.input_inertia_kg_m2")),
            road_load_constant=float(get("body.rolling_coefficient")) * mass * float(get("body.gravity_m_s2"))
            + float(get("body.road_load_f0_N")),
            road_load_linear=float(get("body.road_load_f1_N_s_per_m")),
            road_load_quadratic=0.5 * float(get("body.air_density_kg_m3")) * float(get("body.frontal_area_m2"))
            * float(get("body.drag_coefficient")) + float(get("body.road_load_f2_N_s2_per_m2")),
        )

    @property
    def gears(self) -> int:
        return len(self.gear_ratios)

    def overall_ratio(self, gear: int) -> float:
        """Gear ratio x final drive ratio of ``gear`` (1-based)."""
        return float(self.gear_ratios[gear - 1]) * self.final_drive

    def rotating_mass_factor(self, gear: int) -> float:
        """delta_n, eq. (14): 1 + J_w/(m R_w^2) + J R^2 R_etaT/(m R_w^2), J = J_e + J_p + J_in."""
        mr2 = self.mass * self.wheel_radius**2
        return 1.0 + self.wheel_inertia / mr2 + self.rotating_inertia * self.overall_ratio(gear) ** 2 * self.efficiency / mr2

    def engine_speed(self, gear: int, speed: float | np.ndarray) -> float | np.ndarray:
        """Engine speed (rad/s) at vehicle ``speed`` (m/s) in ``gear``, eq. (15) inverted."""
        return np.asarray(speed) * self.overall_ratio(gear) / self.wheel_radius

    def speed_range(self, gear: int) -> tuple[float, float]:
        """Vehicle speeds (m/s) at the engine's idle and top speed in ``gear``."""
        scale = self.wheel_radius / self.overall_ratio(gear)
        return self.engine.idle_speed * scale, self.engine.top_speed * scale

    def max_speed_per_gear(self) -> np.ndarray:
        """Top vehicle speed (m/s) of each gear, for ``check_speed_ranges``."""
        return np.array([self.speed_range(gear)[1] for gear in range(1, self.gears + 1)])

    def road_load(self, speed: float | np.ndarray) -> np.ndarray:
        """F_r + F_a (+ coast-down terms) on level road (N) at ``speed`` (m/s >= 0)."""
        v = np.asarray(speed, float)
        return self.road_load_constant + self.road_load_linear * v + self.road_load_quadratic * v * v

    def brake_torque(self, gear: int, pedal: float, speed: float | np.ndarray) -> np.ndarray:
        """Engine brake torque (N m) at ``pedal`` (1) and vehicle ``speed`` (m/s) in ``gear``."""
        return self.engine.brake_torque(pedal, self.engine_speed(gear, speed))

    def acceleration(self, gear: int, pedal: float, speed: float | np.ndarray) -> np.ndarray:
        """Vehicle acceleration (m/s2), eq. (13) with F_b = 0: (T_b R R_etaT / R_w - F) / (delta_n m)."""
        wheel_force = self.brake_torque(gear, pedal, speed) * self.overall_ratio(gear) * self.efficiency / self.wheel_radius
        return (wheel_force - self.road_load(speed)) / (self.rotating_mass_factor(gear) * self.mass)
