"""Terminal progress of a local study run, and its run directory (checkpoint, history, study)."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from solver.outputs import atomic_write, finite
from solver.recorder import GenerationRecord
from solver.study import Study


STUDY_FILE = "study-resolved.json"
# A resumed run may go on for more generations than its checkpoint's run was set up for
# (solver.runner.extend_generations); every other difference of the study is refused.
EXTENSIBLE = ("algorithm", "generations")


class RunDirectory:
    """``--out`` of ``mountopt study run``: checkpoint.pkl and history.jsonl, written after
    every generation so a killed run resumes from its last generation, and the study they
    belong to (its system inlined), so ``--resume`` can refuse another one."""

    def __init__(self, path: Path):
        self.path = path
        self.checkpoint_path = path / "checkpoint.pkl"
        self.history_path = path / "history.jsonl"
        self.study_path = path / STUDY_FILE

    def save_study(self, document: dict) -> None:
        """Record the study of the run (``Study.to_json()``); a re-loadable study file itself."""
        self.path.mkdir(parents=True, exist_ok=True)
        atomic_write(self.study_path, json.dumps(finite(document), indent=1) + "\n")

    def saved_study(self) -> dict | None:
        """The recorded study; None in a run directory from before it was recorded.
        ValueError if the file does not hold a JSON object."""
        if not self.study_path.is_file():
            return None
        document = json.loads(self.study_path.read_bytes())
        if not isinstance(document, dict):
            raise ValueError(f"a JSON {type(document).__name__}, not a study")
        return document

    def has_checkpoint(self) -> bool:
        return self.checkpoint_path.is_file()

    def load_checkpoint(self) -> bytes | None:
        return self.checkpoint_path.read_bytes() if self.has_checkpoint() else None

    def save_generation(self, record: GenerationRecord, checkpoint: bytes) -> None:
        """Append the record to history.jsonl (synced), then replace the checkpoint.

        Appending keeps each generation's cost constant (rewriting the file made a run
        quadratic in its generations). After a crash the file may hold a torn last line, or
        records newer than the checkpoint; a resumed run writes those generations again
        (identically: the run is deterministic), and :meth:`history` keeps the last record
        of each generation and skips lines that do not parse.
        """
        self.path.mkdir(parents=True, exist_ok=True)
        line = (json.dumps(finite(record.to_dict())) + "\n").encode()
        with open(self.history_path, "ab+") as fh:
            if fh.tell() > 0:  # end a line torn by a crash, or this record would be glued to it
                fh.seek(-1, os.SEEK_END)
                if fh.read(1) != b"\n":
                    line = b"\n" + line
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())
        atomic_write(self.checkpoint_path, checkpoint)

    def history(self) -> list[GenerationRecord]:
        """The run's records, one per generation (the last written), in generation order."""
        if not self.history_path.is_file():
            return []
        latest: dict[int, GenerationRecord] = {}
        for line in self.history_path.read_text().splitlines():
            try:
                record = GenerationRecord(**json.loads(line))
            except (ValueError, TypeError):  # a line torn by a crash in the middle of an append
                continue
            latest[record.generation] = record
        return [latest[g] for g in sorted(latest)]


_MISSING = object()


def _shown(value) -> str:
    return "(none)" if value is _MISSING else json.dumps(value, ensure_ascii=False)


def _difference(name: str, old, new) -> str:
    """``name old ≠ new``, or only what differs when the values are long (lists, the system's parts)."""
    if isinstance(old, list) and isinstance(new, list) and len(old) != len(new):
        return f"{name} {len(old)} ≠ {len(new)} entries"
    old_text, new_text = _shown(old), _shown(new)
    if len(old_text) + len(new_text) <= 60:
        return f"{name} {old_text} ≠ {new_text}"
    return f"{name} differs"


def study_differences(saved: dict, current: dict) -> list[str]:
    """The top- and second-level fields in which the study ``current`` (``Study.to_json()``)
    differs from the recorded one, as ``name old ≠ new``, in document order; a raised
    ``algorithm.generations`` is no difference (see EXTENSIBLE)."""
    current = json.loads(json.dumps(finite(current)))  # as the recorded one went through JSON
    out = []
    for key in [*saved, *(k for k in current if k not in saved)]:
        old, new = saved.get(key, _MISSING), current.get(key, _MISSING)
        if old == new:
            continue
        if not (isinstance(old, dict) and isinstance(new, dict)):
            out.append(_difference(key, old, new))
            continue
        for sub in [*old, *(k for k in new if k not in old)]:
            a, b = old.get(sub, _MISSING), new.get(sub, _MISSING)
            raised = (key, sub) == EXTENSIBLE and isinstance(a, int) and isinstance(b, int) and b > a
            if a != b and not raised:
                out.append(_difference(f"{key}.{sub}", a, b))
    return out


class ProgressBar:
    """One self-overwriting line on stderr: generation, evaluations/s, feasible share, HV, ETA."""

    WIDTH = 24

    def __init__(self, study: Study, enabled: bool = True):
        self.study = study
        self.enabled = enabled and sys.stderr is not None
        self.tty = self.enabled and sys.stderr.isatty()

    def update(self, r: GenerationRecord) -> None:
        if not self.enabled:
            return
        total = self.study.generations
        done = int(self.WIDTH * r.generation / total)
        rate = r.n_systems / r.elapsed_s if r.elapsed_s > 0 else float("nan")
        eta = r.elapsed_s / r.generation * (total - r.generation)
        line = (
            f"gen {r.generation:>3}/{total} [{'#' * done}{'.' * (self.WIDTH - done)}] "
            f"{rate:9,.0f} eval/s  feasible {100 * r.feasible / r.population:5.1f}%  "
            f"HV {r.hypervolume:.4f}  ETA {eta:5.1f} s"
        )
        sys.stderr.write(("\r" + line) if self.tty else line + "\n")
        sys.stderr.flush()

    def close(self) -> None:
        if self.tty:
            sys.stderr.write("\n")
