"""Shipped scenarios are found by name (repository first, then the installed share)."""

from __future__ import annotations

from pathlib import Path

import pytest

from birotor_tools.scenario import ScenarioError, find_scenario, load_scenario

ROOT = Path(__file__).resolve().parents[4]


@pytest.mark.parametrize('name', ['demo_inflight_failure', 'demo_inflight_failure.yaml'])
def test_a_shipped_scenario_is_found_by_name(name: str) -> None:
    expected = ROOT / 'ros_ws' / 'scenarios' / 'demo_inflight_failure.yaml'
    assert find_scenario(name, ROOT) == expected


def test_a_study_is_found_by_name() -> None:
    path = find_scenario('study_paper_law_on_consistent_model', ROOT)
    assert path == ROOT / 'ros_ws' / 'scenarios' / 'studies' / \
        'study_paper_law_on_consistent_model.yaml'


def test_outside_the_repository_the_installed_copies_are_used(tmp_path: Path) -> None:
    # A root without the repository's folders: the name resolves to the birotor_tools share,
    # and the default vehicle file to birotor_sim's.
    scenario = load_scenario('paper_case_a', tmp_path)
    assert scenario.name == 'paper_case_a'
    assert scenario.path.parent.name == 'scenarios' and 'share' in scenario.path.parts
    assert scenario.vehicle_file.name == 'pelican.yaml' and scenario.vehicle_file.is_file()


def test_a_path_is_taken_as_given(tmp_path: Path) -> None:
    path = tmp_path / 'mine.yaml'
    path.write_text('name: mine\nduration_s: 1.0\n')
    assert find_scenario(path, ROOT) == path
    assert find_scenario(str(path), ROOT) == path


def test_an_unknown_name_says_where_it_looked() -> None:
    with pytest.raises(ScenarioError, match=r"no scenario 'no_such_scenario'.*ros_ws/scenarios"):
        find_scenario('no_such_scenario', ROOT)
