"""The benchmarks behind `make bench*`: each module runs as `python -m rangeslam.benchmarks.NAME` and
prints its figures with an in-process baseline. Not part of the tools' command line."""
