"""rangeslam host tools: run the core on logs, simulate, evaluate, tune and push profiles."""

__version__ = "0.1.0"
