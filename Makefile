# navlab: two commands do all set-up on a fresh machine with Python >= 3.10 and make.
#   make lab    create .venv if missing, install the kit (pinned), open JupyterLab on notebooks/
#   make test   the same set-up (plus test extras), then the whole suite at the smoke budget
# Set-up is idempotent: a stamp file records what was installed, and a second run installs
# nothing unless pyproject.toml or constraints.txt changed.

PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
PIP    := $(BIN)/python -m pip
# pytest workers; CI machines have 2 cores
WORKERS ?= 2
# per-cell timeout for notebooks (nbmake) and whole-test timeout (pytest-timeout), seconds
CELL_TIMEOUT ?= 300
TEST_TIMEOUT ?= 900
# what `make test` executes: unit tests, every chapter notebook, and the course
TEST_PATHS ?= tests notebooks
# JupyterLab refuses to run as root unless told; containers and CI often are root
LAB_FLAGS ?= $(if $(filter 0,$(shell id -u)),--allow-root)

.PHONY: lab test hub-test report book setup setup-test benchmarks assignments clean-venv

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(VENV)/.stamp-lab: pyproject.toml constraints.txt | $(BIN)/python
	$(PIP) install --disable-pip-version-check -c constraints.txt -e .
	touch $@

$(VENV)/.stamp-test: pyproject.toml constraints.txt | $(BIN)/python
	$(PIP) install --disable-pip-version-check -c constraints.txt -e '.[test,ray,course,hub,book]'
	touch $@ $(VENV)/.stamp-lab

# JupyterHub's proxy (configurable-http-proxy, a Node.js program) for the course hub and tests/deploy/, pinned
# with its whole dependency tree by deploy/jupyterhub/proxy/package-lock.json, installed into $(VENV)/node.
# Without npm this only warns: tests/deploy/ then skips (and fails under CI=true, where it must run).
# (wildcard: the student release copies this Makefile without deploy/, and needs no proxy)
PROXY_LOCK := $(wildcard deploy/jupyterhub/proxy/package.json deploy/jupyterhub/proxy/package-lock.json)
$(VENV)/.stamp-proxy: $(PROXY_LOCK) | $(BIN)/python
	@if command -v npm >/dev/null 2>&1; then \
		mkdir -p $(VENV)/node && cp $(PROXY_LOCK) $(VENV)/node/ && \
		echo "npm ci --prefix $(VENV)/node  (configurable-http-proxy)" && \
		npm ci --prefix $(VENV)/node --no-audit --no-fund && touch $@; \
	else \
		echo "make: npm not found, so no configurable-http-proxy: tests/deploy/ (the course hub) will be skipped," \
		     "or fail under CI=true; install Node.js >= 20 with npm, then run make setup-test again"; \
	fi

setup: $(VENV)/.stamp-lab
setup-test: $(VENV)/.stamp-test $(if $(PROXY_LOCK),$(VENV)/.stamp-proxy)

# jupyter-config/ holds the kit's JupyterLab settings (no news pop-up, no update check). It is added to
# JUPYTER_CONFIG_PATH, so the user's own ~/.jupyter settings still apply and win.
LAB_ENV := JUPYTER_CONFIG_PATH="$(CURDIR)/jupyter-config$${JUPYTER_CONFIG_PATH:+:$$JUPYTER_CONFIG_PATH}"

lab: setup
	$(LAB_ENV) $(BIN)/jupyter lab $(LAB_FLAGS) notebooks/

test: setup-test
	NAVLAB_BUDGET=smoke MPLBACKEND=Agg $(BIN)/python -m pytest -n $(WORKERS) --dist worksteal --durations=20 \
		--nbmake --nbmake-timeout=$(CELL_TIMEOUT) --timeout=$(TEST_TIMEOUT) $(TEST_PATHS)

# the course hub for real (deploy/jupyterhub/): JupyterHub, nbgitpuller and two students in chromium; it
# saves results/screenshots/hub_two_students.png (make test runs it too, as part of tests/)
# the committed paper-scale report: shipped agents only, nothing trained (tests/test_report_committed.py checks it
# is not older than data/pretrained/); chapters without their full agents are marked "not run at full". It starts
# from an empty results/report-full: a reused result is keyed on the shipped records only, so after a change to a
# chapter's claims code it would keep the old verdicts (≈ 3.5 min fresh on the 2-core box, ch06 2.5 of it)
report: setup-test
	rm -rf results/report-full
	MPLBACKEND=Agg $(BIN)/navlab report --budget full --no-train --out docs/report --results results/report-full

hub-test: setup-test
	NAVLAB_BUDGET=smoke MPLBACKEND=Agg $(BIN)/python -m pytest -p no:xdist -rP --durations=5 \
		--timeout=$(TEST_TIMEOUT) tests/deploy

# the course book (book/, book/README.md): the six chapters executed at BUDGET (smoke: CI; `make book BUDGET=quick`:
# the published book), their notes, the syllabus, the assignments' student copies (navlab course release), the
# notation and the report, into book/_build/html/ (git-ignored); any warning (a cell error, a broken internal link
# or citation) fails it. tests/test_book.py builds it at smoke during `make test`.
BUDGET ?= smoke
book: setup-test
	$(BIN)/python book/navlab_book.py --budget $(BUDGET) --cell-timeout $(CELL_TIMEOUT)

# the course's autograded assignments: otter assign -> course/_build/<name>/{student,autograder}
# (git ignores course/_build; tests/test_course.py builds and grades them itself during `make test`)
assignments: setup-test
	$(BIN)/python -m navlab.course build --out course/_build

benchmarks: setup-test
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b || exit 1; done

clean-venv:
	rm -rf $(VENV)
