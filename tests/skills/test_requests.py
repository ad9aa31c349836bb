"""A mission's object request: asked for, known to be something else, or not identified."""

from __future__ import annotations

from skills.requests import is_requested


def test_a_request_names_models_or_categories_and_leaves_the_unidentified_in_doubt() -> None:
    assert is_requested(None, None, None) is True                      # no request: every object
    assert is_requested(None, "mug-01", "mug") is True
    assert is_requested(("mug",), "mug-01", "mug") is True             # by category
    assert is_requested(("plate", "book"), "plate", "dishware") is True   # by model id
    assert is_requested(("book",), "mug-01", "mug") is False           # recognised as something else
    assert is_requested(("book",), None, None) is None                 # not identified
    assert is_requested(["book"], "mug-01", None) is False             # a model of no category
