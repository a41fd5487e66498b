"""``flexarm cache [--prune] [--json]``: the numba kernel cache of this version and of others.

Every flexarm version keeps its compiled kernels in a directory of its own
(:mod:`flexarm_model.numba_cache`); a compile removes other versions' directories unused for
30 days. This command lists them; ``--prune`` removes every other version's directory now
(not one that a running flexarm process uses).
"""
from .common import add_json_argument, print_json


def register(subparsers):
    p = subparsers.add_parser(
        "cache", help="the compiled-kernel cache: this version's and others'",
        description="Show where this version's compiled numba kernels are cached, which "
                    "paths are compiled, and the caches of other flexarm versions; with "
                    "--prune remove those of other versions.")
    p.add_argument("--prune", action="store_true",
                   help="remove the caches of every other flexarm version (not this "
                        "version's, not one a running flexarm process uses)")
    add_json_argument(p)
    p.set_defaults(func=run)


def run(args):
    import datetime
    import os

    from ..numba_cache import (PRUNE_AFTER_S, cache_dir, is_compiled, other_caches, prune,
                               size_bytes)
    from ..warmup import MARKERS
    path = cache_dir()
    if path is None:
        info = {"cache_dir": None, "user_cache": True}
        if args.json:
            print_json(info)
        else:
            print("the kernel cache is the one you chose (NUMBA_CACHE_DIR or "
                  "NUMBA_CACHE_LOCATOR_CLASSES is set): flexarm does not manage it")
        return 0
    removed, in_use = prune(0.0, path) if args.prune else ([], [])
    others = other_caches(path)
    info = {"cache_dir": path,
            "bytes": size_bytes(path) if os.path.isdir(path) else 0,
            "compiled": {p: is_compiled(m) for p, m in MARKERS.items()},
            "others": [{"dir": d, "bytes": b, "last_used": used} for d, b, used in others],
            "removed": [{"dir": d, "bytes": b} for d, b in removed],
            "kept_in_use": in_use}
    if args.json:
        print_json(info)
        return 0
    done = ", ".join(p for p, ok in info["compiled"].items() if ok) or "none yet"
    print(f"this version: {path} ({info['bytes'] / 1e6:.0f} MB; compiled paths: {done})")
    if removed:
        print(f"removed {len(removed)} cache(s) of other versions "
              f"({sum(b for _, b in removed) / 1e6:.0f} MB)")
    for d in in_use:
        print(f"kept {d}: a running flexarm process uses it")
    if not others:
        print("no caches of other versions")
        return 0
    print(f"other versions: {len(others)} cache(s), {sum(b for _, b, _ in others) / 1e6:.0f} MB "
          f"(a compile removes those unused for {PRUNE_AFTER_S / 86400:.0f} days; --prune "
          f"removes them now)")
    for d, b, used in sorted(others, key=lambda o: -o[2]):   # the newest first
        when = datetime.datetime.fromtimestamp(used).strftime("%Y-%m-%d %H:%M")
        print(f"  {os.path.basename(d)}  {b / 1e6:6.0f} MB  last used {when}")
    return 0
