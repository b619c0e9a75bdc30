"""Readers and writers. BGR images and millimetre depth never leave this package."""

from signscene.io.dataset import Dataset, EnvironmentEntry, open_dataset
from signscene.io.query import Query, QueryOption, read_query, write_query
from signscene.io.rosbag import RosbagSequence, convert_rosbag, is_rosbag, open_rosbag, open_sequence
from signscene.io.signgapore import (
    CameraConvention,
    GravityCheck,
    ImuData,
    Scenario,
    ScenarioWriter,
    open_scenario,
)
from signscene.io.tasks import DEAD_END, TaskGraph, read_task, write_task

__all__ = [
    "DEAD_END",
    "CameraConvention",
    "Dataset",
    "EnvironmentEntry",
    "GravityCheck",
    "ImuData",
    "Query",
    "QueryOption",
    "RosbagSequence",
    "Scenario",
    "ScenarioWriter",
    "TaskGraph",
    "convert_rosbag",
    "is_rosbag",
    "open_dataset",
    "open_rosbag",
    "open_scenario",
    "open_sequence",
    "read_query",
    "read_task",
    "write_query",
    "write_task",
]
