"""Exports of a results folder (docs/export.md): each plan as CSV, the robot as URDF and MJCF."""

from rlocp.export.folder import EXPORT_FILE, MJCF_FILE, URDF_FILE, export_results
from rlocp.export.mjcf import robot_mjcf
from rlocp.export.plan_csv import read_plan_csv, write_plan_csv
from rlocp.export.tree import robot_tree
from rlocp.export.urdf import robot_urdf

__all__ = ["EXPORT_FILE", "MJCF_FILE", "URDF_FILE", "export_results", "robot_mjcf", "read_plan_csv",
           "write_plan_csv", "robot_tree", "robot_urdf"]
