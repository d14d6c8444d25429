"""Implementation of planner.replan (in progress)."""


def run(*a, **k):
    raise NotImplementedError("planner.replan: implementation in progress")
