"""The per-skill time profile of a run (what metrics.json's ``skill_time`` reports)."""

from __future__ import annotations

from executive.profile import SkillProfile
from executive.runner import Runner
from executive.tree import create_root
from skills.fake import FakeWorld, make_fake_skills
from skills.result import FailureReason


class _Clock:
    """A simulated clock that each fake step advances by 0.5 s."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_profile_counts_what_each_skill_did_and_its_simulated_time() -> None:
    clock = _Clock()
    skills = make_fake_skills(("mug-1",), world=FakeWorld(), steps=3,
                              scripts={"grasp": [FailureReason.GRASP_SLIPPED]})
    for s in skills.values():  # every step of every skill takes 0.5 simulated seconds
        inner = s._step

        def stepped(inner=inner):  # type: ignore[no-untyped-def]
            clock.t += 0.5
            return inner()

        s._step = stepped  # type: ignore[method-assign]
    runner = Runner(create_root(), skills=skills, sim_clock=clock).setup()
    runner.write_mission()
    rep = runner.run()
    assert rep.status == "SUCCESS"
    times = rep.metrics["skill_time"]
    # the profile saw exactly the starts and results the fakes saw
    for name, s in skills.items():
        if s.starts:
            assert times[name]["starts"] == s.starts, name
            assert times[name]["steps"] == s.step_calls, name
            assert times[name]["sim_s"] == 0.5 * times[name]["steps"], name
        else:
            assert name not in times
    assert times["grasp"]["starts"] == 2 and times["grasp"]["failed"] == 1 and times["grasp"]["succeeded"] == 1
    assert sum(t["sim_s"] for t in times.values()) == clock.t
    # most wall time first
    walls = [t["wall_s"] for t in times.values()]
    assert walls == sorted(walls, reverse=True)


def test_profiled_skill_passes_attributes_through() -> None:
    skills = make_fake_skills(("mug-1",))
    prof = SkillProfile(skills)
    assert prof.skills["grasp"].name == "grasp"
    assert prof.skills["grasp"].starts == skills["grasp"].starts
    assert prof.as_dict() == {}  # nothing started


def test_a_profiled_skill_can_be_copied() -> None:
    import copy  # noqa: PLC0415

    skills = make_fake_skills(("mug-1",))
    timed = SkillProfile(skills).skills["grasp"]
    assert copy.copy(timed).skill is skills["grasp"]   # no endless lookup of .skill while copying
