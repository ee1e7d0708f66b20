"""A design search's Optuna journal (``DIR/study.journal``): its records appended whole, a damaged one refused
with the reason, and the outcome of each trial it holds."""

import json
from pathlib import Path

from tether_viz.studies.tables import LineLog, whole_lines


def damaged_journal(journal: Path, err: Exception) -> str:
    """Why a journal Optuna cannot replay is refused: its first record that is not JSON, else Optuna's error."""

    def is_json(line: bytes) -> bool:
        try:
            json.loads(line)
        except ValueError:
            return False
        return True

    lines = journal.read_bytes().splitlines()
    i = next((k for k, line in enumerate(lines, start=1) if not is_json(line)), None)
    where = f"its record {i} is not JSON" if i else f"its records do not replay ({type(err).__name__}: {err})"
    return (
        f"{journal}: the search's journal is damaged: {where}; its trials cannot be read back: start afresh with "
        "another --out (or delete the folder)"
    )


def whole_line_journal(path: Path):
    """Optuna's journal file, its records appended whole or not at all. Optuna's own backend leaves the part of a
    record that fitted when a write fails (a full disk, a file-size limit, a kill), and the next record appended
    after it makes the journal unreadable; here a failed append is cut off again, raised as an OSError naming the
    journal, and a part record left by a kill is cut off when the journal is opened."""
    from optuna.storages.journal import JournalFileBackend

    class WholeLineJournal(JournalFileBackend):
        def append_logs(self, logs: list) -> None:  # one writer: the search's own process (workers only run)
            with LineLog(path) as log:
                log.write("".join(json.dumps(entry, separators=(",", ":")) + "\n" for entry in logs))

    whole_lines(path)  # cuts off a part record a kill left
    return WholeLineJournal(str(path))


def trial_status(trial) -> str:
    """A trial's outcome: "ok" (told complete), "failed" (told failed, with its reason) or "interrupted" (cut off
    before it was told, or told failed when a resumed search runs it again)."""
    from optuna.trial import TrialState

    status = trial.user_attrs.get("status")
    if (status, trial.state) in (("ok", TrialState.COMPLETE), ("failed", TrialState.FAIL)):
        return status
    return "interrupted"
