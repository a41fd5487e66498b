"""Sweep results on disk: one Parquet part per finished row, merged into results.parquet.

Layout of an output directory::

    sweep.json          the spec's identity (model digest, base, rows) and the run's notes
    rows/row-00012.parquet   one finished row (written when it finishes, atomically)
    results.parquet     all rows, merged (rewritten when the sweep ends or is interrupted)
    summary.md, plots/  (:mod:`flexarm_bringup.sweep.summary`)

A part is written to a temporary name and renamed, so a part file is always
complete: an interrupted sweep loses no finished row, and ``--resume`` reads
the parts to skip them. Columns of a row: ``row_index``, ``key``, ``group``,
``label``, ``status`` ('ok' or 'error'), ``error``, ``params`` (canonical JSON
of the row's own settings), one column per swept setting (named by its path;
lists as JSON text), the metrics (nested ones flattened with dots, e.g.
``peak_force.e1``), and ``worker``, ``run_uid``, ``cpu_s``, ``row_wall_s``,
``model_builds``, ``worker_rows``, ``kernel_cache_hits``, ``kernel_compiles``.
"""
import json
import os
from pathlib import Path

from .spec import canonical, digest

META = ("worker", "run_uid", "cpu_s", "model_builds", "worker_rows", "kernel_cache_hits",
        "kernel_compiles")


class StoreError(ValueError):
    """An output directory that cannot take this sweep (one-line message)."""


def _scalar(v):
    if isinstance(v, (list, dict)):
        return json.dumps(v, sort_keys=True)
    if hasattr(v, "item"):
        return v.item()
    return v


def flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, name + "."))
        else:
            out[name] = _scalar(v)
    return out


def flat_record(rec, swept):
    """The columns of one row record (:func:`flexarm_bringup.sweep.job.run_row`)."""
    row = rec["row"]
    out = {"row_index": int(row["index"]), "key": row["key"], "group": row["group"],
           "label": row["label"], "status": rec["status"], "error": rec["error"],
           "params": canonical(row["params"])}
    for path in swept:
        out[path] = _scalar(row["params"].get(path))
    out.update(flatten(rec["metrics"] or {}))
    for k in META:
        out[k] = rec.get(k)
    out["row_wall_s"] = rec.get("wall_s")
    return out


class Store:
    """The output directory of one sweep."""

    def __init__(self, out_dir):
        self.dir = Path(out_dir)
        self.rows_dir = self.dir / "rows"
        self.results = self.dir / "results.parquet"
        self.meta = self.dir / "sweep.json"
        self._written = {}     # part path -> its table, for the parts this process wrote

    def part(self, index):
        return self.rows_dir / f"row-{int(index):05d}.parquet"

    def check(self, spec, resume):
        """Raise :class:`StoreError` if the directory cannot take ``spec`` (nothing written).

        That is: results of a sweep are there and ``resume`` is False, or they belong
        to a different sweep (another spec, model or rows).
        """
        ident_digest = digest(spec.identity())
        if self.dir.exists() and not self.dir.is_dir():
            raise StoreError(f"--out {self.dir} is a file, not a directory")
        if self.meta.exists():
            old = json.loads(self.meta.read_text())
            if not resume:
                raise StoreError(f"{self.dir} already holds a sweep ({old.get('name')!r}); "
                                 f"give --resume to continue it or another --out")
            if old.get("identity") != ident_digest:
                raise StoreError(f"{self.dir} holds a different sweep ({old.get('name')!r}: "
                                 f"another spec, model or rows); --resume continues only the "
                                 f"same sweep, use another --out")
        elif resume and self.rows_dir.is_dir() and any(self.rows_dir.iterdir()):
            raise StoreError(f"{self.dir}: rows/ without sweep.json: not a sweep directory")
        return ident_digest

    def open(self, spec, resume):
        """Prepare the directory; returns {row_index: status} of rows already there."""
        ident_digest = self.check(spec, resume)
        self.rows_dir.mkdir(parents=True, exist_ok=True)
        tmp = self.meta.with_suffix(".json.tmp")
        tmp.write_text(json.dumps({"name": spec.name, "source": str(spec.source),
                                   "identity": ident_digest, "n_rows": len(spec.rows),
                                   "swept": spec.swept, "baseline": spec.baseline},
                                  indent=2, default=str) + "\n")
        os.replace(tmp, self.meta)
        return self.done()

    def done(self):
        """{row_index: status} of the part files present."""
        import pyarrow.parquet as pq
        out = {}
        for p in sorted(self.rows_dir.glob("row-*.parquet")):
            t = pq.read_table(p, columns=["row_index", "status"])
            for i, s in zip(t.column("row_index").to_pylist(), t.column("status").to_pylist()):
                out[int(i)] = s
        return out

    def write_row(self, rec, swept):
        """Write one finished row as its part file (atomically)."""
        import pyarrow as pa
        import pyarrow.parquet as pq
        flat = flat_record(rec, swept)
        p = self.part(flat["row_index"])
        tmp = p.with_name(p.name + ".tmp")
        table = pa.Table.from_pylist([flat])
        pq.write_table(table, tmp)
        os.replace(tmp, p)
        self._written[p] = table
        return flat

    def merge(self):
        """results.parquet from all parts (row order); returns the table (or None)."""
        import pyarrow as pa
        import pyarrow.parquet as pq
        parts = sorted(self.rows_dir.glob("row-*.parquet"))
        if not parts:
            return None
        # the parts written here are not read back (a read costs more than the write)
        tables = [self._written[p] if p in self._written else pq.read_table(p) for p in parts]
        table = pa.concat_tables(tables, promote_options="permissive")
        table = table.sort_by("row_index")
        tmp = self.results.with_name(self.results.name + ".tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, self.results)
        return table


def read_results(out_dir):
    """The rows of a sweep's results.parquet as a list of dicts (row order)."""
    import pyarrow.parquet as pq
    return pq.read_table(Path(out_dir) / "results.parquet").to_pylist()
