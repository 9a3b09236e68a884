# Quick start: `make demo` and `make test` on a fresh clone. Both create .venv if missing.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
FMU_DIR := build/fmus

.PHONY: demo test lint fmus clean bench paper

# `make paper`: the paper's figure sweeps, each resumable (a rerun skips finished cases), then one
# report of the fig2, fig3 and fig4 folders together, and one with fig4_steady (fig4's cases
# measured once stationary) in fig4's place (README.md, "Reproducing the paper")
PAPER := results/paper
PAPER_SWEEPS := fig2 fig3 fig4 fig6 transverse fig4_steady
PAPER_REPORT := fig2 fig3 fig4
PAPER_REPORT_STEADY := fig2 fig3 fig4_steady

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

fmus: $(STAMP)
	$(VENV)/bin/encounter build-fmus --out $(FMU_DIR)

demo: $(STAMP) fmus
	$(VENV)/bin/encounter demo --out results/demo

test: $(STAMP) fmus
	$(VENV)/bin/ruff check .
	$(PY) -m pytest -q -n auto --dist loadfile

paper: $(STAMP) fmus
	set -e; for f in $(PAPER_SWEEPS); do \
	  $(VENV)/bin/encounter sweep scenarios/$$f.toml --workers 2 --out $(PAPER)/$$f \
	    --trims $(PAPER)/trims; \
	done
	$(VENV)/bin/encounter plot $(addprefix $(PAPER)/,$(PAPER_REPORT)) --out $(PAPER)
	$(VENV)/bin/encounter plot $(addprefix $(PAPER)/,$(PAPER_REPORT_STEADY)) --out $(PAPER)/steady

bench: $(STAMP) fmus
	$(PY) bench/run_all.py

lint: $(STAMP)
	$(VENV)/bin/ruff check .

clean:
	rm -rf build results .pytest_cache
