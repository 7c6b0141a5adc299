"""An interrupted episode run resumes where it stopped: the episodes it played are kept in its
journal and not played again, and the outputs are those of a run never stopped."""

import csv
import json

import pytest

from controller.app import episodes
from controller.app.episodes import SourceSpec, run_grasp
from controller.app.journal import Journal, run_fingerprint

WALL = ("wall_s", "realtime_factor")
ORACLE = SourceSpec("oracle")
_RUN = episodes.EpisodeRunner.run


def _rows(path):
    with open(path) as fh:
        return [{k: v for k, v in r.items() if k not in WALL} for r in csv.DictReader(fh)]


class _Counting:
    """EpisodeRunner.run, counted, raising KeyboardInterrupt (Ctrl-C) on call ``stop``."""

    def __init__(self, monkeypatch, stop=None):
        self.calls = []
        self.stop = stop

        def run(runner, task, *args, **kwargs):
            self.calls.append(task.seed)
            if len(self.calls) == self.stop:
                raise KeyboardInterrupt
            return _RUN(runner, task, *args, **kwargs)

        monkeypatch.setattr(episodes.EpisodeRunner, "run", run)


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    out = tmp_path_factory.mktemp("whole")
    run_grasp(ORACLE, 3, 300, out, progress=False)
    return _rows(out / "episodes.csv")


@pytest.mark.slow
def test_a_stopped_run_resumes_to_the_same_rows(whole, tmp_path, monkeypatch):
    first = _Counting(monkeypatch, stop=3)
    with pytest.raises(KeyboardInterrupt):
        run_grasp(ORACLE, 3, 300, tmp_path, progress=False)
    journal = tmp_path / "episodes.partial.jsonl"
    assert len(journal.read_text().splitlines()) == 1 + 2  # the header and two episodes
    assert not (tmp_path / "episodes.csv").exists()
    again = _Counting(monkeypatch)
    run_grasp(ORACLE, 3, 300, tmp_path, progress=False)
    assert first.calls == [300, 301, 302] and again.calls == [302]  # only the one not played
    assert _rows(tmp_path / "episodes.csv") == whole
    assert not journal.exists()  # the outputs are whole: the journal has served


@pytest.mark.slow
def test_a_journal_of_other_code_or_a_cut_line_is_not_trusted(whole, tmp_path, monkeypatch):
    _Counting(monkeypatch, stop=3)
    with pytest.raises(KeyboardInterrupt):
        run_grasp(ORACLE, 3, 300, tmp_path, progress=False)
    journal = tmp_path / "episodes.partial.jsonl"
    head, one, two = journal.read_text().splitlines()
    journal.write_text("\n".join([head, one, two[: len(two) // 2]]) + "\n")  # cut short
    cut = _Counting(monkeypatch)
    run_grasp(ORACLE, 3, 300, tmp_path, progress=False)
    assert cut.calls == [301, 302] and _rows(tmp_path / "episodes.csv") == whole
    # another fingerprint (other code, models or libraries): every episode is played again
    stale = json.dumps({**json.loads(head), "fingerprint": "0" * 64})
    journal.write_text("\n".join([stale, one, two]) + "\n")
    other = _Counting(monkeypatch)
    run_grasp(ORACLE, 3, 300, tmp_path, progress=False)
    assert other.calls == [300, 301, 302] and _rows(tmp_path / "episodes.csv") == whole


def test_the_fingerprint_follows_the_model_file(tmp_path):
    model = tmp_path / "m.npz"
    model.write_bytes(b"one")
    spec = SourceSpec("detector", "ahsl-plus", str(model))
    a = run_fingerprint([spec])
    assert run_fingerprint([spec]) == a != run_fingerprint([ORACLE])
    model.write_bytes(b"two")
    assert run_fingerprint([spec]) != a
    j = Journal(tmp_path / "j.jsonl", a)
    j.add("task", {"seed": 1, "x": 0.5})
    j.close()
    assert Journal(tmp_path / "j.jsonl", a).done == {"task": {"seed": 1, "x": 0.5}}
    assert Journal(tmp_path / "j.jsonl", run_fingerprint([spec])).done == {}
    # a run stopped in the middle of a line: the next one's rows start on a line of their own
    with open(tmp_path / "j.jsonl", "a") as fh:
        fh.write('{"task": "cut", "row": {"se')
    j = Journal(tmp_path / "j.jsonl", a)
    j.add("next", {"seed": 2})
    j.close()
    assert Journal(tmp_path / "j.jsonl", a).done == {"task": {"seed": 1, "x": 0.5},
                                                      "next": {"seed": 2}}
