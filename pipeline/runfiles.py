"""Files of a run folder: hashing, atomic writes, typed loading with stale-input checks."""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, TypeVar

from pydantic import BaseModel, ValidationError

from pipeline.errors import BadInput, StaleInput, validation_fault
from pipeline.resources import bundled_name, resolve_name

M = TypeVar("M", bound=BaseModel)


def sha256_file(path: Path) -> str:
    """Hex sha256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def recorded_path(path: Path, run_dir: Path) -> str:
    """How an input is named in an artifact: relative to the run folder when inside it,
    ``bundled:<relative>`` for a file layup ships (so a run folder stays valid when the
    install moves), else absolute."""
    path = Path(path).resolve()
    try:
        return path.relative_to(Path(run_dir).resolve()).as_posix()
    except ValueError:
        return bundled_name(path) or str(path)


def resolve_recorded(name: str, run_dir: Path) -> Path:
    """Inverse of :func:`recorded_path`."""
    path = resolve_name(name)
    return path if path.is_absolute() else Path(run_dir) / path


def input_ref(path: Path, run_dir: Path) -> dict:
    """``{"path", "sha256"}`` of an input file, as artifacts record it."""
    return {"path": recorded_path(path, run_dir), "sha256": sha256_file(Path(path))}


def check_inputs(inputs, run_dir: Path, artifact: Path) -> None:
    """Refuse an artifact whose recorded inputs no longer match the files they name."""
    for ref in inputs:
        path = resolve_recorded(ref.path, run_dir)
        if not path.is_file():
            raise StaleInput(f"made from {ref.path}, which is gone; rerun the stage that writes it", file=artifact)
        if sha256_file(path) != ref.sha256:
            raise StaleInput(
                f"made from {ref.path}, which has changed since; rerun this stage (or `layup run --force`)",
                file=artifact,
            )


def inputs_current(inputs, run_dir: Path) -> bool:
    """True when every recorded input still exists with the recorded hash."""
    for ref in inputs:
        path = resolve_recorded(ref.path, run_dir)
        if not path.is_file() or sha256_file(path) != ref.sha256:
            return False
    return True


def load_artifact(
    path: Path, model: type[M], *, stage_hint: str, verify: bool = True, run_dir: Path | None = None
) -> M:
    """Read an artifact through its pydantic model; a wrong or stale file fails here, naming the field.

    ``stage_hint`` is the command that writes the file, named in the message when it is missing.
    Recorded inputs are resolved against ``run_dir`` (default: the artifact's folder).
    """
    path = Path(path)
    if not path.is_file():
        raise BadInput(f"not found; run `{stage_hint}` first", file=path)
    try:
        artifact = model.model_validate_json(path.read_bytes())
    except ValidationError as error:
        raise BadInput(validation_fault(error), file=path) from None
    if verify:
        check_inputs(artifact.inputs, run_dir or path.parent, path)
    return artifact


def write_atomic(path: Path, data: bytes | str) -> None:
    """Write a file so that it appears whole or not at all."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = data.encode() if isinstance(data, str) else data
    handle, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as out:
            out.write(raw)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def dump_artifact(model: BaseModel) -> str:
    """JSON text of an artifact, with ``schema`` as the key."""
    return model.model_dump_json(by_alias=True, indent=1)


class StagedOutputs:
    """Files a stage writes, kept in a hidden folder until the stage succeeds.

    ``path(name)`` gives where to write ``name`` (relative to the run folder);
    on success every file moves into place, the main artifact last; on failure
    none of them appears and earlier outputs of the same names are removed,
    so no half-written or stale artifact of this stage is left behind.
    """

    def __init__(self, run_dir: Path, names: list[str]):
        self.run_dir = Path(run_dir)
        self.names = names
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.tmp = Path(tempfile.mkdtemp(dir=self.run_dir, prefix=".staging-"))

    def path(self, name: str) -> Path:
        target = self.tmp / name
        target.parent.mkdir(parents=True, exist_ok=True)
        return target

    def write(self, name: str, data: bytes | str) -> Path:
        target = self.path(name)
        target.write_bytes(data.encode() if isinstance(data, str) else data)
        return target

    def write_artifact(self, name: str, model: BaseModel) -> Path:
        return self.write(name, dump_artifact(model))

    def commit(self, main: str) -> None:
        written = [p for p in self.tmp.rglob("*") if p.is_file()]
        order = sorted(written, key=lambda p: p.relative_to(self.tmp).as_posix() == main)
        for source in order:
            target = self.run_dir / source.relative_to(self.tmp)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(source, target)
        shutil.rmtree(self.tmp, ignore_errors=True)

    def abort(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)
        for name in self.names:
            (self.run_dir / name).unlink(missing_ok=True)


@contextmanager
def staged_outputs(run_dir: Path, main: str, also: list[str] = ()) -> Iterator[StagedOutputs]:
    """Context for a stage's outputs: ``main`` is its artifact, ``also`` the other files it owns."""
    outputs = StagedOutputs(run_dir, [main, *also])
    try:
        yield outputs
    except BaseException:
        outputs.abort()
        raise
    outputs.commit(main)
