from pathlib import Path

import pytest

from placer_core.geometry import rot_x
from worlds.labels import (
    LABELS_DIR,
    category_rule,
    orientation_preferences,
    semantic_preferences,
    semantically_correct,
    stacked_correct,
)

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "labels"


@pytest.mark.skipif(not SHARED.is_dir(), reason="../shared/labels is not present on this machine")
def test_shipped_labels_are_byte_identical_to_shared():
    names = sorted(p.name for p in SHARED.iterdir() if p.is_file())
    assert names, "shared labels folder is empty"
    for name in names:
        assert (LABELS_DIR / name).read_bytes() == (SHARED / name).read_bytes(), name


def test_label_tables_parse_with_the_documented_rules():
    assert len(orientation_preferences()) == 19
    sem = semantic_preferences()
    assert len({c for c, _ in sem}) == 16 and len({a for _, a in sem}) == 16
    assert semantically_correct("book", "bookshelf") and not semantically_correct("shoe", "table")
    # stacking: same category below, or a book/box; a plate on a phone is wrong
    assert stacked_correct("dishware", "cabinet", "dishware")
    assert stacked_correct("mug", "table", "book")
    assert not stacked_correct("dishware", "cabinet", "computer_accessory")
    plate_rack = orientation_preferences()[("plate", "rack")]
    assert plate_rack.preferred(rot_x(1.45)) and not plate_rack.preferred(rot_x(0.2))  # vertical in a rack
    assert category_rule("big_bottle", "fridge") is not None  # the "*" rule applies
    assert category_rule("book", "table") is None  # no rule: any stable pose counts
