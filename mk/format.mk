# Formatting: ruff for Python, clang-format (Debian clang-format) for C, when installed.
.PHONY: format
format: .venv/.stamp ## format the Python (ruff) and, with clang-format installed, the C sources
	@$(ROOT)/.venv/bin/ruff format host_tools/src tests/python
	@if command -v clang-format >/dev/null; then \
		find lib drivers host_tools/native tests/c -name '*.[ch]' -print0 | xargs -0 clang-format -i; \
	else echo "format: clang-format not installed (apt-get install clang-format); C left as it is"; fi
