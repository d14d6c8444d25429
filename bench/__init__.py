"""Benchmarks (run from the repository root: ``python -m bench.NAME``) and the independent
oracle of ``bench/oracle`` that tests check plans with."""
