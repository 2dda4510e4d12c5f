"""The evolve progress: a rich bar on a terminal, a line per generation elsewhere, with the same fields."""

import io

from services.run.evolve import Progress
from services.run.experiment import ExperimentSpec
from services.run.pipeline import GenerationRecord


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _record(stage: str, generation: int) -> GenerationRecord:
    return GenerationRecord(stage, generation, 2, 12.5, 3.25, 3.0, 0.5, 12.5, 0.05, 4, 0, 2.0)


def test_a_terminal_gets_a_bar_and_a_log_gets_one_line_per_generation():
    spec = ExperimentSpec.make("single-a", "F2", "smoke", 1)
    for stream in (_Terminal(), io.StringIO()):
        progress = Progress(spec, stream)
        progress.update(_record("single-a", 0))
        progress.update(_record("single-a", 1))
        progress.stage_done("single-a")
        progress.close()
        assert progress.done == spec.world_steps()  # every step of the run is counted once
        text = stream.getvalue()
        assert "single-a" in text and "gen 2/2" in text and "12.500" in text and "2.0 eval/s" in text
        assert "ETA" in text
    lines = io.StringIO()
    progress = Progress(spec, lines)
    progress.update(_record("single-a", 0))
    assert lines.getvalue().count("\n") == 1 and "\r" not in lines.getvalue()
