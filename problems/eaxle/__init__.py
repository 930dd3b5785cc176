from problems.eaxle.study import eaxle_problem

__all__ = ["eaxle_problem"]
