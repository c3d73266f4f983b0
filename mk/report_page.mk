# The tune-profile --report page checked in headless Chromium (tests/python/_browser.py drives it over
# the DevTools pipe) and the command runner for external SLAM systems.
APT_EXTRA += chromium

.PHONY: test-report-page test-tuner-runner
test-report-page: .venv/.stamp ## load the tuning report in headless chromium: no errors, images, links, screenshot
	@$(PY) -m pytest -q tests/python/test_tuning_report_page.py $(PYTEST_ARGS)

test-tuner-runner: .venv/.stamp build ## tune-profile's command runner and --render-template (external systems)
	@$(PY) -m pytest -q tests/python/test_tuning_runner_command.py $(PYTEST_ARGS)
