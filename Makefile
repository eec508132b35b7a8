# Two commands for a fresh clone: `make demo` and `make test`.
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo experiment test check bench clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/seeingeye launch launch/navlab.toml --record out/navlab.mcap
	$(VENV)/bin/seeingeye record info out/navlab.mcap
	$(VENV)/bin/seeingeye record plot out/navlab.mcap --out out/navlab.png
	@echo "Look at it: open out/navlab.mcap in the Foxglove app with the layout launch/foxglove-layout.json,"
	@echo "or without the app: out/navlab.png, and '.venv/bin/seeingeye record video out/navlab.mcap' for out/navlab.mp4."

experiment: $(STAMP)
	$(VENV)/bin/seeingeye experiment exploration

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy
	$(PY) -m pytest -q --durations=15

# the edit-test loop: ruff, mypy, the tests that start no process (under 90 s on two cores)
check: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy
	$(PY) -m pytest -q -m "not processes" --durations=5

bench: $(STAMP)
	$(VENV)/bin/seeingeye bench planning

clean:
	rm -rf $(VENV) build *.egg-info
