"""The paper study: experiments P1-P6, their metrics and the paper's claims (``turbotrack paper``)."""

from .claims import evaluate_claims
from .paper import bench_paper, build_experiments, paper_command, run_study

__all__ = ["run_study", "paper_command", "bench_paper", "build_experiments", "evaluate_claims"]
