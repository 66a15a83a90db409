"""Atomic file output: write to a temporary file beside the target, then rename."""
from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator

__all__ = ['atomic_path', 'write_text_atomic', 'OutputSet']


@contextlib.contextmanager
def atomic_path(path: str) -> Iterator[str]:
    """Yield a temporary path in the target's folder; renamed to ``path`` only on success
    (an output set of one file)."""
    with OutputSet() as out:
        yield out.file(path)


def write_text_atomic(path: str, text: str) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, 'w') as f:
            f.write(text)


class OutputSet:
    """Outputs that belong together, written as a set.

    Each file and folder is written to a temporary path beside its target; leaving the
    ``with`` block normally moves them all in (a folder replaces the old one whole, so no stale
    file stays), an exception (Ctrl-C included) removes them and leaves the old set untouched.

        with OutputSet() as out:
            write(out.file('motions.bag')); write_csvs(out.folder('csv'))
    """

    def __init__(self) -> None:
        self._staged: list[tuple[str, str, bool]] = []        # (temporary, target, folder)

    def file(self, path: str) -> str:
        folder = os.path.dirname(os.path.abspath(path))
        os.makedirs(folder, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix='.' + os.path.basename(path) + '.', dir=folder)
        os.close(fd)
        os.chmod(tmp, 0o666 & ~_umask())   # mkstemp makes 0600; give the usual permissions
        self._staged.append((tmp, path, False))
        return tmp

    def folder(self, path: str) -> str:
        parent = os.path.dirname(os.path.abspath(path.rstrip('/')))
        os.makedirs(parent, exist_ok=True)
        tmp = tempfile.mkdtemp(prefix='.' + os.path.basename(path.rstrip('/')) + '.', dir=parent)
        os.chmod(tmp, 0o777 & ~_umask())
        self._staged.append((tmp, path, True))
        return tmp

    def commit(self) -> None:
        old = []
        for tmp, target, is_folder in self._staged:
            if is_folder:
                if os.path.exists(target):
                    aside = tempfile.mkdtemp(prefix='.old.', dir=os.path.dirname(
                        os.path.abspath(target.rstrip('/'))))
                    os.rename(target, os.path.join(aside, 'x'))
                    old.append(aside)
                os.rename(tmp, target)
            else:
                os.replace(tmp, target)
        self._staged = []
        for aside in old:
            shutil.rmtree(aside, ignore_errors=True)

    def discard(self) -> None:
        for tmp, _, is_folder in self._staged:
            if is_folder:
                shutil.rmtree(tmp, ignore_errors=True)
            elif os.path.exists(tmp):
                os.unlink(tmp)
        self._staged = []

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.commit()
        else:
            self.discard()


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask
