"""Benchmark harness (paper section 4): per-query grounding, parsing, tasks, baselines, reports."""
