"""Exports of a results folder (docs/export.md): each plan as CSV, the robot as URDF and MJCF."""
