# Every target installs uv when it is missing and syncs the locked environment first.
SHELL := bash
UV := $(shell command -v uv 2>/dev/null || { python3 -m pip install --quiet uv >&2 && command -v uv || echo python3 -m uv; })
RUN := $(UV) run --frozen

.PHONY: sync demo test fuzz long bench lint format table1 tsne table2 table3 fewshot
PROFILE ?= small

# --compile-bytecode: every tool starts without compiling its imports (torch's alone take seconds), also where
# Python may not write .pyc files (PYTHONDONTWRITEBYTECODE, read-only installs).
sync:
	$(UV) sync --frozen --compile-bytecode

demo: sync
	$(RUN) bash scripts/demo.sh

test: sync
	$(RUN) pytest

# the long fuzz run of corrupted stores, npz files and checkpoints; FUZZ_EXAMPLES=N cases each (default 300)
fuzz: sync
	$(RUN) pytest -m fuzz tests/test_fuzz_inputs.py tests/test_fuzz_checkpoints.py

# the full matrices behind quick tests (every long-running command interrupted by SIGINT and by SIGTERM) and the
# compiled training run
long: sync
	$(RUN) pytest -m long tests/test_interrupts.py tests/advdex_train/test_throughput.py

# the paper's tables and figures (docs/tables.md): PROFILE=smoke (minutes, any numbers), small (this CPU), paper
table1 tsne table2 table3 fewshot: sync
	$(RUN) advdex-tables $@ --profile $(PROFILE)

bench: sync
	$(RUN) python bench/run_all.py

lint: sync
	$(RUN) ruff check .
	$(RUN) ruff format --check .

format: sync
	$(RUN) ruff check --fix .
	$(RUN) ruff format .
