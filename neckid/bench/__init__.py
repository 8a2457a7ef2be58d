"""Benchmarks: ``neckid bench NAME`` runs ``neckid.bench.NAME`` (speed vs a named baseline)."""

__all__: list[str] = []
