"""Benchmark (issue 2, §9): raw mj_step vs controlled step vs reference integrator. Thin: calls mjarm.bench."""
import sys

from mjarm.bench import main

if __name__ == "__main__":
    sys.exit(main(as_json="--json" in sys.argv))
