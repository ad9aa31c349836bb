"""Realising a strategy in pybullet and scoring it with the labels."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from placer_core.geometry import transform_from
from worlds.bullet.realise import Planned, realise
from worlds.bullet.stability import StabilityTester
from worlds.sampling import sampler_for
from worlds.scene import SCENE_DIR, load_scene


def _scene(objects: list[str]):  # type: ignore[no-untyped-def]
    text = (SCENE_DIR / "table-small.yaml").read_text()
    head, rest = text.split("\nobjects:\n", 1)
    tail = rest[rest.index("\nscatter:"):]
    body = "".join(f"  - model: {m}\n" for m in objects)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "tiny.yaml"
        path.write_text(head + "\nobjects:\n" + body + tail.lstrip("\n"))
        return load_scene(path)


def _stable_pose(scene, oid: str, shift: float):  # type: ignore[no-untyped-def]
    """A candidate on the table that the labels' single-object test calls stable."""
    area = scene.area("table-small")
    obj = scene.object(oid).model
    cand = sampler_for(obj, area.model, area.world2area, seed=1).sample(60, np.random.default_rng(1))
    tester = StabilityTester()
    try:
        for T in cand.world2obj[cand.kind == 0]:
            T = T.copy()
            T[:3, 3] = area.world2area[:3, 3] + np.array([shift, 0.0, T[2, 3] - area.world2area[2, 3]])
            if tester.test(obj, T, area.model, area.world2area).stable:
                return T
    finally:
        tester.close()
    raise AssertionError("no stable candidate")


def test_realise_scores_good_floating_and_wrong_placements() -> None:
    scene = _scene(["book-01", "shoe-01", "box-01"])
    book = _stable_pose(scene, "book-01", -0.15)
    shoe = _stable_pose(scene, "shoe-01", 0.15)
    box = _stable_pose(scene, "box-01", 0.0)
    floating = transform_from(box[:3, :3], box[:3, 3] + np.array([0.0, 0.0, 0.4]))
    plan = {"book-01": Planned(book, "area", "table-small"), "shoe-01": Planned(shoe, "area", "table-small"),
            "box-01": Planned(floating, "area", "table-small")}
    res = realise(scene, plan)
    by = {s.id: s for s in res.objects}
    assert by["book-01"].stable and by["book-01"].correct
    assert by["shoe-01"].stable and not by["shoe-01"].correct  # a shoe on a table: label 0
    assert not by["box-01"].stable and by["box-01"].reason in ("moved", "moving")
    assert res.St == 100.0 * 2 / 3
    assert res.Co == 100.0 * 2 / 3
    assert 0.0 <= res.St <= 100.0 and 0.0 <= res.Co <= 100.0
    # Sc: the one area got (1 + 0.5 + 0.5) / 3 of 5
    assert abs(res.Sc - 5.0 * (1.0 + 0.5 + 0.5) / 3) < 1e-9


def test_unplanned_objects_count_as_failures() -> None:
    scene = _scene(["book-01", "box-01"])
    book = _stable_pose(scene, "book-01", 0.0)
    res = realise(scene, {"book-01": Planned(book, "area", "table-small")})
    assert res.St == 50.0 and res.Co == 50.0
    assert {s.id: s.reason for s in res.objects}["box-01"] == "unplaced"


def test_placement_checker_passes_a_resting_pile_and_fails_an_overhang() -> None:
    from worlds.bullet.realise import placement_checker  # noqa: PLC0415

    scene = _scene(["book-01", "box-01"])
    area = scene.area("table-small")
    book = _stable_pose(scene, "book-01", 0.0)
    tester = StabilityTester()
    try:
        check = placement_checker(scene, ["book-01", "box-01"], ["table-small"], tester)
        assert check(0, book, 0, [])
        # the same pose with its centre 5 cm beyond the table's edge tips off
        edge = area.world2area[:3, 3] + area.world2area[:3, 0] * (area.model.shape.extents()[0] / 2 + 0.05)
        over = transform_from(book[:3, :3], (edge[0], edge[1], book[2, 3]))
        assert not check(0, over, 0, [])
        # a box released just above the book's top, with the book (dynamic) below it
        lo, hi = (np.asarray(b) for b in scene.object("book-01").model.shape.bounds())
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        top = float((corners @ book[:3, :3].T + book[:3, 3])[:, 2].max())
        bottom = -float(np.asarray(scene.object("box-01").model.shape.bounds()[0])[2])
        on_book = transform_from(np.eye(3), (book[0, 3], book[1, 3], top + bottom + 0.002))
        assert check(1, on_book, 0, [(0, book)])
        off_book = transform_from(np.eye(3), (book[0, 3], book[1, 3], top + bottom + 0.30))
        assert not check(1, off_book, 0, [(0, book)])  # dropped 30 cm: it does not come to rest as planned
    finally:
        tester.close()


def test_joint_checker_fails_objects_that_only_fail_together() -> None:
    from worlds.bullet.realise import joint_checker, placement_checker  # noqa: PLC0415

    scene = _scene(["book-01", "box-01"])
    book = _stable_pose(scene, "book-01", -0.15)
    box = _stable_pose(scene, "box-01", 0.15)
    joint = joint_checker(scene, ["book-01", "box-01"], ["table-small"])
    assert joint([(0, book, 0, None), (1, box, 0, None)]) == set()
    # the box where the book is: each passes alone, together they interpenetrate and fly apart
    clash = transform_from(box[:3, :3], (book[0, 3], book[1, 3], box[2, 3]))
    tester = StabilityTester()
    try:
        check = placement_checker(scene, ["book-01", "box-01"], ["table-small"], tester)
        assert check(0, book, 0, []) and check(1, clash, 0, [])
    finally:
        tester.close()
    assert joint([(0, book, 0, None), (1, clash, 0, None)]) >= {1}
