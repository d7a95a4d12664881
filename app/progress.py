"""Terminal progress of a local study run, and its run directory (checkpoint + history)."""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from solver.outputs import atomic_write, finite
from solver.recorder import GenerationRecord
from solver.study import Study


class RunDirectory:
    """``--out`` of ``mountopt study run``: checkpoint.pkl and history.jsonl, written after
    every generation so a killed run resumes from its last generation."""

    def __init__(self, path: Path):
        self.path = path
        self.checkpoint_path = path / "checkpoint.pkl"
        self.history_path = path / "history.jsonl"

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
        line = (f"gen {r.generation:>3}/{total} [{'#' * done}{'.' * (self.WIDTH - done)}] "
                f"{rate:9,.0f} eval/s  feasible {100 * r.feasible / r.population:5.1f}%  "
                f"HV {r.hypervolume:.4f}  ETA {eta:5.1f} s")
        sys.stderr.write(("\r" + line) if self.tty else line + "\n")
        sys.stderr.flush()

    def close(self) -> None:
        if self.tty:
            sys.stderr.write("\n")
