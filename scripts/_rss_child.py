"""Run ``python -m MODULE ARGS...`` and print this process's peak RSS (KB) to stderr at the
end: what scripts/bench_log_memory.py measures, one process per run."""

import resource
import runpy
import sys

if __name__ == "__main__":
    assert sys.argv[1] == "-m", "usage: _rss_child.py -m MODULE [ARGS...]"
    module, sys.argv = sys.argv[2], [sys.argv[2], *sys.argv[3:]]
    code = 0
    try:
        runpy.run_module(module, run_name="__main__", alter_sys=True)
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    sys.stderr.write(f"peak RSS KB {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}\n")
    sys.exit(code)
