"""The README's generated tables equal the tables the code reads (parameters, topics)."""

from __future__ import annotations

from pathlib import Path

from vtol_tracking import readme

REPO = Path(__file__).resolve().parents[1]


def test_readme_tables_are_the_parameter_and_topic_tables():
    text = (REPO / 'README.md').read_text()
    assert readme.render(text) == text, 'run `python -m vtol_tracking.readme` to update README.md'


def test_every_topic_and_parameter_appears_in_the_readme():
    from vtol_tracking.ros import params, topics

    text = (REPO / 'README.md').read_text()
    for t in topics.TOPICS:
        assert f'| `{t.name}` |' in text, t.name
    for row in params.parameter_table():
        assert f'| `{row[0]}` |' in text, row[0]
