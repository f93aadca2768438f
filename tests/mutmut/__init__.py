"""Mutation testing with mutmut over whole modules (docs/testing.md)."""
