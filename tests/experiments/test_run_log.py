"""RunLog: an experiment's finished runs in a JSON-lines file, read back for a resumed run."""

import dataclasses

from drake_grasp.experiments.run_log import RunLog


@dataclasses.dataclass
class _Run:
    object: str
    seed: int
    weight: float

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def test_runs_appended_are_read_back_by_job_and_none_keeps_nothing(tmp_path):
    key = lambda r: (r.object, r.seed)  # noqa: E731
    log = RunLog(tmp_path / "exp", "runs.jsonl", _Run, key)
    assert log.done() == {}  # no file yet
    log.append(_Run("milk", 0, 0.5))
    log.append(_Run("milk", 1, 0.7))
    again = RunLog(tmp_path / "exp", "runs.jsonl", _Run, key)  # a resumed experiment
    assert again.done() == {("milk", 0): _Run("milk", 0, 0.5), ("milk", 1): _Run("milk", 1, 0.7)}
    nothing = RunLog(None, "runs.jsonl", _Run, key)
    nothing.append(_Run("jug", 0, 0.1))
    assert nothing.path is None and nothing.done() == {}


def test_a_resumed_run_skips_only_the_runs_it_accepts(tmp_path):
    # the weight experiment accepts only runs made with its settings (settings_fingerprint)
    key = lambda r: (r.object, r.seed)  # noqa: E731
    log = RunLog(tmp_path, "runs.jsonl", _Run, key)
    log.append(_Run("milk", 0, 0.5))
    log.append(_Run("milk", 0, 0.9))  # the same job made again with other settings
    log.append(_Run("jug", 0, 0.1))
    assert log.done(lambda r: r.weight < 0.6) == {("milk", 0): _Run("milk", 0, 0.5), ("jug", 0): _Run("jug", 0, 0.1)}
    assert log.done()[("milk", 0)].weight == 0.9  # without a filter the last line per job
