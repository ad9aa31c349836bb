"""Script a task in a few lines: put the juice box in the recycle bin (fake skills here).

Run: ``.venv/bin/python examples/juice_to_bin.py``. With the pybullet robot, pass the real
skill registry instead of ``make_fake_skills`` (same names and goal types).
"""

from __future__ import annotations

from executive.api import Task
from skills.base import Fault, FaultInjector, FaultKind
from skills.fake import FakeWorld, make_fake_skills


def main() -> dict:
    """Run the task once with a scripted grasp slip; returns the metrics."""
    world = FakeWorld()
    injector = FaultInjector([Fault("grasp", FaultKind.GRASP_SLIP, attempt=1)])
    skills = make_fake_skills(["juice-box"], world=world, injector=injector, areas=["recycle_bin-1"])

    task = Task("put juice in bin").localise().pick("juice-box").place_on("recycle_bin-1")
    report = task.run(skills)

    print(report.status, report.metrics["placed"], "placed,", report.metrics["recoveries_by_kind"], "recoveries")
    assert world.held is None
    return report.metrics


if __name__ == "__main__":
    main()
