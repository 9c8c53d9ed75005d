"""Shared test set-up.

Under mutmut (``make mutate``, docs/testing.md) every mutated function is called through a
trampoline, which triples the stack depth of the parser's recursive descent: the 200-level
nesting tests would overflow Python's default recursion limit there, and only there.
"""

import os
import sys

if "MUTANT_UNDER_TEST" in os.environ:
    sys.setrecursionlimit(20_000)
