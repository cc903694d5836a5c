"""Many radio maps at once: the per-plan outage summary `piprl radio build --all-tasks` prints."""

from __future__ import annotations

import pytest

from piprl.radio.batch import BuildResult, outage_by_scene


def test_outage_is_averaged_per_floor_plan_in_first_seen_order():
    results = [BuildResult(scene, (0.0, 0.0), "", 0.0, True, share)
               for scene, share in [("Hometown", 0.1), ("Azusa", 0.3), ("Hometown", 0.2), ("Azusa", 0.1)]]
    assert outage_by_scene(results) == {"Hometown": pytest.approx(0.15), "Azusa": pytest.approx(0.2)}
    assert list(outage_by_scene(results)) == ["Hometown", "Azusa"]
