"""Benchmarks: each writes JSON under reports/bench/ (run as python -m benchmarks.<name>)."""
