"""Validation scenes: the classic fracture benchmarks as scene files (``ductile run <file>``).

Each file names its reference (paper, experiment or closed form) in comments beside the
parameters; the registered case of the same name in :mod:`verification.cases.validation`
runs it and compares with the reference.
"""
