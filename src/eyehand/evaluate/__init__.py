"""Evaluation above inspection: metrics, runners and reports (see docs/eval.md)."""
