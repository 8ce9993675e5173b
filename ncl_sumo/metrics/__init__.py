"""Metrics of a run (SPEC §7), pure functions over the recorded trajectory table and SUMO's outputs."""
from ncl_sumo.metrics.efficiency import average_travel_speed, completed_trips, low_speed_share, speed_time_series, total_delay
from ncl_sumo.metrics.pet import area_crossings, classify_pet, pet_class_counts, pet_pairs
from ncl_sumo.metrics.safety import DeadlockReport, deadlocks, footprint_collisions, footprints_overlap, junction_spans_of
from ncl_sumo.metrics.summary import compute_metrics, to_plain
from ncl_sumo.metrics.sumo_outputs import count_collisions, read_collisions, read_ssm_pets, read_tripinfo

__all__ = [
    "average_travel_speed", "completed_trips", "low_speed_share", "speed_time_series", "total_delay",
    "area_crossings", "classify_pet", "pet_class_counts", "pet_pairs",
    "DeadlockReport", "deadlocks", "footprint_collisions", "footprints_overlap", "junction_spans_of",
    "compute_metrics", "to_plain",
    "count_collisions", "read_collisions", "read_ssm_pets", "read_tripinfo",
]
