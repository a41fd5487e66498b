"""The output directory of ``flexarm run``: staged beside OUT, moved into place at the end.

A run writes into ``<OUT>.incomplete-<random>`` next to OUT and renames it to OUT
only when summary.json is written (:meth:`StagedOutput.commit`), so a directory
named OUT is always a complete result (its summary.json says ``done``,
``error`` or ``interrupted``), and a directory whose name says ``incomplete``
is one whose run was killed outright (SIGKILL, power loss). A run refused
before it started leaves nothing (:meth:`StagedOutput.discard`).
"""
import datetime
import os
import shutil
import tempfile
from pathlib import Path


class OutputExists(ValueError):
    """OUT is a file, or a directory that is not empty (a result already)."""


def check_out(out):
    """Refuse an ``--out`` that would overwrite or mix with something.

    Parameters
    ----------
    out : str or Path

    Returns
    -------
    Path

    Raises
    ------
    OutputExists
        OUT is an existing file, or a directory that is not empty.
    """
    out = Path(out)
    if out.is_dir():
        if any(out.iterdir()):
            what = "a results directory" if (out / "summary.json").exists() else "a directory"
            raise OutputExists(f"--out {out}: {what} that is not empty exists there; choose "
                               f"another output directory")
    elif out.exists() or out.is_symlink():
        raise OutputExists(f"--out {out}: a file exists there; choose another output directory")
    return out


def default_out_dir(model, base="results"):
    """``results/<model>-<date-time>`` (``-2``, ``-3``, ... if taken)."""
    name = Path(str(model)).stem
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = Path(base) / f"{name}-{stamp}"
    k = 1
    while out.exists():
        k += 1
        out = Path(base) / f"{name}-{stamp}-{k}"
    return out


class StagedOutput:
    """A temporary directory beside ``out`` that becomes ``out`` on :meth:`commit`.

    Parameters
    ----------
    out : str or Path
        Final directory (checked with :func:`check_out`).
    default : bool
        ``out`` was chosen by :func:`default_out_dir`: if a concurrent run took the name
        meanwhile, :meth:`commit` picks the next free ``-k`` suffix instead of failing.
    """

    def __init__(self, out, default=False):
        self.out = check_out(out)
        self.default = default
        self.path = None

    def open(self):
        """Create the staging directory (and OUT's parents); return its path."""
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self.path = Path(tempfile.mkdtemp(prefix=f"{self.out.name}.incomplete-",
                                          dir=self.out.parent))
        return self.path

    def commit(self, write):
        """Finish and move the staging directory to OUT (an empty OUT is replaced).

        Parameters
        ----------
        write : callable(Path)
            Writes the last file(s) (summary.json) into :attr:`path`, given the final
            directory they must name; called again if that name changes.

        Returns
        -------
        Path
            The final directory.

        Raises
        ------
        OutputExists
            OUT was created meanwhile by someone else (explicit ``--out``); the result
            stays in the staging directory, which the message names.
        """
        target = self.out
        for k in range(2, 1000):
            write(target)
            try:
                os.rename(self.path, target)    # replaces an empty directory, nothing else
            except OSError:
                if not self.default:
                    raise OutputExists(f"{target} appeared during the run; the result is in "
                                       f"{self.path}") from None
                target = self.out.with_name(f"{self.out.name}-{k}")
                continue
            self.path = None
            return target
        raise OutputExists(f"no free name beside {self.out}; the result is in {self.path}")

    def discard(self):
        """Remove the staging directory (a run refused or failed before it began)."""
        if self.path is not None:
            shutil.rmtree(self.path, ignore_errors=True)
            self.path = None
