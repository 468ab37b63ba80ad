"""Shift schedules: the schedule type, its TOML file format and simple design rules."""

from orchestrator.schedules.files import list_schedules, load_schedule, read_schedule, write_schedule
from orchestrator.schedules.rule import buffer_zone_downshift, engine_speed_rule, vehicle_speed
from orchestrator.schedules.schedule import ScheduleError, ShiftSchedule, check_schedule

__all__ = [
    "ScheduleError",
    "ShiftSchedule",
    "buffer_zone_downshift",
    "check_schedule",
    "engine_speed_rule",
    "list_schedules",
    "load_schedule",
    "read_schedule",
    "vehicle_speed",
    "write_schedule",
]
