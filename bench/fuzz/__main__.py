"""``python -m bench.fuzz``: ``explore bench fuzz``, its result as JSON on stdout."""
import json

from bench.fuzz.benchmark import bench_fuzz

if __name__ == "__main__":  # pragma: no cover
    print(json.dumps(bench_fuzz(), indent=1))
