"""Helpers of the test suite (on ``sys.path`` through ``tests/``; never installed)."""
