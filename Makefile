# Two commands do everything on a fresh machine: `make demo` and `make test`.
# Both create .venv with python3.12 if it is missing and install the project with its test extra.
PYTHON ?= python3.12
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export HF_HUB_OFFLINE ?= 1
export OMP_NUM_THREADS ?= 1
export MPLBACKEND ?= Agg

.PHONY: demo test lint typecheck install clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test,dqn,dev]"
	touch $(STAMP)

install: $(STAMP)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

typecheck: $(STAMP)
	$(BIN)/mypy -p lerobot_matt

# Parallel over the cores (pytest-xdist, work stealing: measured faster here than longest-first `load`
# scheduling or a second pass beside the first); then the closed-loop tests once more under ATen's
# portable kernels: a closed loop amplifies float rounding, so a property they check must hold on any CPU.
test: lint typecheck
	$(BIN)/python -m pytest -q -n auto --dist worksteal
	ATEN_CPU_CAPABILITY=default $(BIN)/python -m pytest -q -n auto --dist worksteal -m closed_loop

demo: $(STAMP)
	$(BIN)/python -m lerobot_matt.demo

clean:
	rm -rf $(VENV) outputs .pytest_cache .mypy_cache .ruff_cache

# The paper's comparison on this repository's code (docs/evaluation.md, "Reproducing the paper's
# comparison"): expert dataset on the four training maps, matt_diff / w/o map / BC / DQN, evaluation on
# the held-out map. Needs the paper's floor plans (MAPS=...). Sizes are those of the 2-core CPU run in
# docs/benchmarks.md ("The paper's Table on the training maps"); raise them on a GPU.
MAPS ?= ../shared/maps
OUT ?= outputs/paper
TRAIN_MAPS = $(MAPS)/train_map_0.png $(MAPS)/train_map_1.png $(MAPS)/train_map_2.png $(MAPS)/train_map_3.png
EPISODES ?= 48
STEPS ?= 4000
DQN_STEPS ?= 100000
# The evaluation episodes: the released evaluation's seeds and length, the values of
# lerobot_matt.envs.presets.REFERENCE_EVAL_SEEDS / REFERENCE_EPISODE_STEPS (tests/test_makefile.py checks).
EVAL_SEEDS ?= 57-76
EVAL_STEPS ?= 1000
TRAIN = $(BIN)/lerobot-train --dataset.repo_id=local/matt_train --dataset.root=$(OUT)/dataset \
	--steps=$(STEPS) --batch_size=16 --num_workers=1 --save_freq=1000 --log_freq=100 --seed=1000
METHODS = matt_diff=$(OUT)/train/matt_diff,matt_diff_safe=$(OUT)/train/matt_diff,matt_diff_shield=$(OUT)/train/matt_diff,matt_diff_nomap=$(OUT)/train/matt_diff_nomap,bc=$(OUT)/train/matt_bc,dqn=$(OUT)/train/dqn,frontier,uncertainty,time,stationary,never_detect

.PHONY: reproduce
reproduce: $(STAMP)
	$(BIN)/lerobot-matt build-dataset --repo-id local/matt_train --root $(OUT)/dataset --maps $(TRAIN_MAPS) \
		--experts frontier,uncertainty,time --episodes $(EPISODES) --max-steps 1000 --workers 2 --seed 0 \
		--env-kwargs '{"preset": "reference", "collision_mode": "block"}' --resume
	$(TRAIN) --config_path=policies/matt_diff/presets/cpu.json --output_dir=$(OUT)/train/matt_diff
	$(TRAIN) --config_path=policies/matt_diff/presets/cpu.json --policy.use_map_encoder=false --policy.safe_sampling=false \
		--policy.clearance_input=false \
		--output_dir=$(OUT)/train/matt_diff_nomap
	$(TRAIN) --config_path=policies/matt_bc/presets/cpu.json --policy.heading_input=true \
		--output_dir=$(OUT)/train/matt_bc
	$(BIN)/lerobot-matt train-dqn --map $(TRAIN_MAPS) --timesteps $(DQN_STEPS) --preset reference \
		--collision-mode block --collision-penalty 1.0 --seed 0 --out $(OUT)/train/dqn
	for p in reference paper; do $(BIN)/lerobot-matt evaluate --map $(MAPS)/evaluation_map.png \
		--seeds $(EVAL_SEEDS) --max-steps $(EVAL_STEPS) --methods $(METHODS) --protocol $$p --workers 2 \
		--out $(OUT)/eval_$$p || exit 1; done

# The shipped model pretrained/matt_diff_cpu (docs/policy.md): recovery data on procedural plans only
# (evaluation_map.png stays out of distribution), the cpu preset, the figures its slow test re-checks,
# and its Hub card (README.md) from its own evaluation on the paper's episodes (needs MAPS).
# The shipped weights were trained on this recipe's data before the experts' near-wall label fix; the
# model this target trains now is the "fixed labels" model of docs/policy.md section 10 (within noise).
SHIP ?= outputs/ship
.PHONY: ship
ship: $(STAMP)
	$(BIN)/lerobot-matt build-dataset --repo-id local/matt_procedural --root $(SHIP)/dataset --maps procedural \
		--experts frontier,uncertainty,time --episodes 120 --max-steps 1000 --workers 2 --seed 0 --recovery \
		--env-kwargs '{"preset": "reference", "collision_mode": "block"}' --resume
	$(BIN)/lerobot-matt build-dataset --repo-id local/matt_procedural_val --root $(SHIP)/dataset_val --maps procedural \
		--experts frontier,uncertainty,time --episodes 9 --max-steps 1000 --workers 2 --seed 777 --recovery \
		--env-kwargs '{"preset": "reference", "collision_mode": "block"}' --resume
	$(BIN)/lerobot-train --config_path=policies/matt_diff/presets/cpu.json --dataset.repo_id=local/matt_procedural \
		--dataset.root=$(SHIP)/dataset --steps=10000 --batch_size=32 --num_workers=1 --save_freq=1000 \
		--log_freq=100 --seed=1000 --output_dir=$(SHIP)/train/matt_diff 2>&1 | tee $(SHIP)/train_matt_diff.log
	$(BIN)/lerobot-matt val-loss --train-dir $(SHIP)/train/matt_diff --root $(SHIP)/dataset_val \
		--train-log $(SHIP)/train_matt_diff.log --log-freq 100 --out $(SHIP)/val_main
	rm -rf pretrained/matt_diff_cpu && mkdir -p pretrained
	cp -r $(SHIP)/train/matt_diff/checkpoints/last/pretrained_model pretrained/matt_diff_cpu
	$(BIN)/lerobot-matt evaluate --map $(MAPS)/evaluation_map.png --seeds $(EVAL_SEEDS) --max-steps $(EVAL_STEPS) \
		--protocol reference --methods matt_diff_safe=pretrained/matt_diff_cpu,matt_diff=pretrained/matt_diff_cpu,frontier,stationary \
		--workers 2 --out $(SHIP)/eval_card
	$(BIN)/python -m lerobot_matt.pretrained pretrained/matt_diff_cpu --results $(SHIP)/eval_card/results.json
