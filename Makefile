# Two entry points: `make run` (the main job) and `make test`. Each creates .venv if needed.
# `make test-fast` leaves out the tests marked slow (more than about 3 s each). Both run on every core.
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
STAMP   = $(VENV)/.installed

.PHONY: bytecode run test test-fast test-durations bench clean constraints gaits replay codesign robustness robustness-cop robustness-entries robustness-scan robustness-summary discover terrain walk-run running noseed

# Reproducible installs: the tested versions pinned by constraints.txt (pyproject.toml keeps
# ranges for library users).
$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -c constraints.txt -e '.[test,mujoco]'
	touch $(STAMP)

# The project's own modules compiled to bytecode before every target (only the files changed
# since are compiled again). pip compiles what it installs, but an editable install leaves the
# project as sources, and where PYTHONDONTWRITEBYTECODE is set (CI images, containers) every
# process compiled every module again: 0.3 s of `biped gaits`' 1.0 s on the 2-core machine
# (docs/performance.md, "Bytecode compiled at install"). Python checks each file's bytecode
# against its source, so a stale one is never used.
PACKAGES = biped biped_fileio gaits models ocp
READY    = $(STAMP) bytecode
bytecode: $(STAMP)
	@$(PY) -m compileall -q $(PACKAGES) >/dev/null

run: $(READY)
	$(VENV)/bin/biped compare

# the gaits compared at the same speeds (results/gaits/GAIT) on the 0.5 m step: ss up to
# 1.5 m/s, ds-ss, heel-toe and docs/gaits/heel-strike.toml up to 1.2 m/s (heel-toe does not
# converge above it on this step, README); then ss and heel-toe on longer steps, where it
# converges: 0.6 m at 1.2 and 1.35 m/s (results/gaits/step-0.6; ss also at 1.5 m/s, where
# heel-toe does not converge on 0.6 m) and 0.7 m at 1.5 m/s (results/gaits/step-0.7)
LONG_STEP = results/gaits/step-0.6
gaits: $(READY)
	$(VENV)/bin/biped compare --gait ss --speeds 0.5,0.75,1.0,1.2,1.35,1.5 --figure-speed 0.75 \
	  --out results/gaits/ss
	$(VENV)/bin/biped compare --gait ds-ss --speeds 0.5,0.75,1.0,1.2 --figure-speed 0.75 \
	  --out results/gaits/ds-ss
	$(VENV)/bin/biped compare --gait heel-toe --speeds 0.5,0.75,1.0,1.2 --figure-speed 0.75 \
	  --out results/gaits/heel-toe
	$(VENV)/bin/biped compare --gait docs/gaits/heel-strike.toml --speeds 0.5,0.75,1.0,1.2 \
	  --figure-speed 0.75 --out results/gaits/heel-strike
	for run in "CK torque 1.2" "CK torque 1.35" "RK torque 1.35" "RK joint-torque 1.35"; do \
	  set -- $$run; for gait in ss heel-toe; do \
	    $(VENV)/bin/biped solve --knee $$1 --cost $$2 --speed $$3 --step 0.6 --gait $$gait \
	      --out $(LONG_STEP) --name $$1_$$2_$${gait}_v$$3_d0.6 || exit $$?; done; done
	$(VENV)/bin/biped solve --speed 1.5 --step 0.6 --gait ss --out $(LONG_STEP) --name CK_torque_ss_v1.5_d0.6
	for run in "CK torque" "RK torque" "RK joint-torque"; do \
	  set -- $$run; for gait in ss heel-toe; do \
	    $(VENV)/bin/biped solve --knee $$1 --cost $$2 --speed 1.5 --step 0.7 --gait $$gait \
	      --out results/gaits/step-0.7 --name $$1_$$2_$${gait}_v1.5_d0.7 || exit $$?; done; done

# the run gait on its 0.5 m step (results/gaits/run, docs/running.md): CK and RK at 2.0, 2.5
# and 3.0 m/s, at the default torque bound and at a stated higher one (RUN_HIGH_BOUND), each
# plotted (chronophotography, foot heights); the 2.5 m/s runs replayed 10 steps in MuJoCo
# before the higher bound's solves; then running.csv (landing speeds, impact losses, the
# motors at the bound and where).  A solve or replay whose JSON is there is not redone.
# RK at 3 m/s does not verify on the default mesh (docs/running.md); it is solved on 60 too.
RUNNING ?= results/gaits/run
RUN_HIGH_BOUND ?= 400
running: $(READY)
	mkdir -p $(RUNNING)
	for bound in 200 $(RUN_HIGH_BOUND); do for knee in CK RK; do for v in 2.0 2.5 3.0; do \
	  stem=$${knee}_run_v$${v}_tau$$bound; [ -f $(RUNNING)/$$stem.json ] && continue; \
	  $(VENV)/bin/biped solve --gait run --knee $$knee --speed $$v --torque-bound $$bound \
	    --out $(RUNNING) --name $$stem > $(RUNNING)/$$stem.txt; \
	  rc=$$?; [ $$rc -le 1 ] || [ $$rc -eq 3 ] || exit $$rc; \
	  [ $$bound != 200 ] || $(VENV)/bin/biped plot $(RUNNING)/$$stem.csv --no-gif || exit $$?; \
	done; done; \
	[ $$bound != 200 ] || for knee in CK RK; do \
	  [ -f $(RUNNING)/$${knee}_run_v2.5_tau200_replay.json ] && continue; \
	  $(VENV)/bin/biped replay $(RUNNING)/$${knee}_run_v2.5_tau200.csv --steps 10 --out $(RUNNING) \
	    > $(RUNNING)/$${knee}_run_v2.5_replay.txt; rc=$$?; [ $$rc -le 1 ] || exit $$rc; \
	done; done
	[ -f $(RUNNING)/RK_run_v3.0_n60_tau200.json ] || $(VENV)/bin/biped solve --gait run --knee RK --speed 3.0 \
	  --intervals 60 --out $(RUNNING) --name RK_run_v3.0_n60_tau200 > $(RUNNING)/RK_run_v3.0_n60_tau200.txt; \
	  rc=$$?; [ $$rc -le 1 ] || [ $$rc -eq 3 ] || exit $$rc
	$(PY) -m biped.studies.walkrun --running $(RUNNING)

# walking against running (results/gaits/walk-run, docs/running.md): ss, ss-soft (ss with its
# landing at <= 1 m/s, docs/gaits/ss-soft.toml), heel-toe and run at WALK_RUN_SPEEDS with a
# free step (0.2-1 m), CK and RK under motor and joint torque, each
# gait a `biped compare --step free` (rows that fail or do not verify are kept; exit codes 1
# and 3 go on), then the merged summary.csv, cheapest.csv, crossover.csv and figures.
WALK_RUN ?= results/gaits/walk-run
WALK_RUN_GAITS ?= ss ss-soft run heel-toe
WALK_RUN_SPEEDS ?= 0.5,1.0,1.5,2.0,2.5,3.0
# 40 intervals at every speed (the default rule would give 120 at 0.5 m/s for a step free up
# to 1 m); a row that fails its verification is refined where it fails, as biped solve does
WALK_RUN_INTERVALS ?= 40
# a part of the speeds solved on its own goes to GAIT@PART (e.g. WALK_RUN_PART=@1.5), merged too
WALK_RUN_PART ?=
# processes per `biped compare` (rows do not depend on it)
WALK_RUN_WORKERS ?= 1
walk-run: $(READY)
	for gait in $(WALK_RUN_GAITS); do \
	  figure=1; [ $$gait = run ] && figure=2.5; \
	  spec=$$gait; [ -f docs/gaits/$$gait.toml ] && spec=docs/gaits/$$gait.toml; \
	  $(VENV)/bin/biped compare --gait $$spec --speeds $(WALK_RUN_SPEEDS) --step free --workers $(WALK_RUN_WORKERS) \
	    --intervals $(WALK_RUN_INTERVALS) --figure-speed $$figure --out $(WALK_RUN)/$$gait$(WALK_RUN_PART); \
	  rc=$$?; [ $$rc -le 1 ] || [ $$rc -eq 3 ] || exit $$rc; \
	done
	$(PY) -m biped.studies.walkrun $(WALK_RUN)

# the best RK radii per speed next to CK, under motor and joint torque, and the cost
# landscape over (r1, r2) at 0.75 m/s (results/codesign; 83 solves, about 2.5 min)
codesign: $(READY)
	$(VENV)/bin/biped codesign --knee RK --free r1,r2 --bounds r1=0.01:0.15,r2=0.01:0.10 \
	  --speeds 0.3:1.2:0.1 --out results/codesign

# the default gaits walked in MuJoCo (results/replay)
replay: $(READY)
	for knee in CK RK; do for gait in ss ds-ss heel-toe; do \
	  stem=$$(echo $$knee | tr A-Z a-z)_$$gait; \
	  $(VENV)/bin/biped solve --knee $$knee --gait $$gait --out results/replay --name $$stem || exit $$?; \
	  for law in pd computed-torque; do \
	    $(VENV)/bin/biped replay results/replay/$$stem.csv --control $$law --out results/replay \
	      --name $${stem}_$$law > results/replay/$${stem}_$$law.txt; \
	    rc=$$?; [ $$rc -le 1 ] || exit $$rc; \
	  done; \
	  $(VENV)/bin/biped replay results/replay/$$stem.csv --velocity measured --out results/replay \
	    --name $${stem}_pd-measured > results/replay/$${stem}_pd-measured.txt; \
	  rc=$$?; [ $$rc -le 1 ] || exit $$rc; \
	done; done
	$(PY) -c "import json, matplotlib; matplotlib.use('Agg'); from pathlib import Path; \
	  from biped.figures.comparison import replay_steps; r = Path('results/replay'); \
	  replay_steps({f.stem[:-3]: json.loads(f.read_text()) for f in sorted(r.glob('*_pd.json'))}, r / 'steps.png', 'PD'); \
	  replay_steps({f.stem[:-16]: json.loads(f.read_text()) for f in sorted(r.glob('*_computed-torque.json'))}, \
	    r / 'steps_computed-torque.png', 'computed torque')"

# closed-loop stability and the robustness envelope in MuJoCo (results/robustness,
# docs/robustness.md): ss and heel-toe at ROBUST_SPEEDS, CK and RK, each solved at its
# defaults, under every law of ROBUST_LAWS; then summary.csv.  A subset, e.g.
#   make robustness ROBUST_SPEEDS=0.75 ROBUST_LAWS=pd
# A law is a --control name, `pd-time` (the plain PD of a time-indexed replay, --index time), or `placement`: PD with swing-foot placement of gain
# ROBUST_PLACEMENT [s] (--foot-placement; biped/replay/placement.py); the law band is placement
# with the dead band ROBUST_DEADBAND [m/s] (--placement-deadband); the law lean is band with the
# trunk's lean before mid-stance, gain ROBUST_LEAN [rad·s/m] and dead band ROBUST_LEAN_DEADBAND [m/s]
# (--trunk-lean, --lean-deadband; biped/replay/placement.py); the law latch is lean latched, at most
# ROBUST_LEAN_RATE [rad/s] (--lean-rate: once per step, released once the speed is back); the law orbit is
# latch engaged only on a coming stall (--lean-orbit: the hip's orbital energy over the ankle < 0), its
# placement gain ROBUST_ORBIT_PLACEMENT [s] (0.2: heel-toe's forward push at mid-step fails at 28 N·s
# with 0.3 and survives 38 with 0.15 or 0.2, docs/robustness.md).  The defaults: PD and the best law, orbit.  ROBUST_GAITS and
# ROBUST_KNEES select the gaits and knees, ROBUST_WORKERS the processes, ROBUST_OPTS adds
# options (e.g. --pushes-only: the push envelope alone).  What results/robustness holds:
#   make robustness ROBUST_SPEEDS=0.75 ROBUST_GAITS=ss ROBUST_LAWS=placement ROBUST_OPTS=--pushes-only
ROBUST_SPEEDS ?= 0.5 0.75 1.0
ROBUST_GAITS ?= ss heel-toe
ROBUST_KNEES ?= CK RK
ROBUST_LAWS ?= pd orbit
ROBUST_PLACEMENT ?= 0.3
ROBUST_ORBIT_PLACEMENT ?= 0.2
ROBUST_DEADBAND ?= 0.1
ROBUST_LEAN ?= 1.0
ROBUST_LEAN_DEADBAND ?= 0.1
ROBUST_LEAN_RATE ?= 10
ROBUST_WORKERS ?= 2
ROBUST_OPTS ?=
# options of the plans' `biped solve` (e.g. --cop-margin 0.05; results/robustness/descent0.3 is
#   make robustness ROBUST_SPEEDS=1.0 ROBUST_GAITS=ss ROBUST_SOLVE_OPTS="--landing-descent 0.3" ROBUST_OUT=results/robustness/descent0.3)
ROBUST_SOLVE_OPTS ?=
ROBUST_OUT ?= results/robustness
robustness: $(READY)
	mkdir -p $(ROBUST_OUT)/gaits
	for v in $(ROBUST_SPEEDS); do for gait in $(ROBUST_GAITS); do for knee in $(ROBUST_KNEES); do \
	  stem=$$(echo $$knee | tr A-Z a-z)_$${gait}_v$$v; \
	  $(VENV)/bin/biped solve --knee $$knee --gait $$gait --speed $$v $(ROBUST_SOLVE_OPTS) --out $(ROBUST_OUT)/gaits \
	    --name $$stem > $(ROBUST_OUT)/gaits/$$stem.txt || exit $$?; \
	  for law in $(ROBUST_LAWS); do \
	    case $$law in placement) opts="--control pd --foot-placement $(ROBUST_PLACEMENT)";; \
	      band) opts="--control pd --foot-placement $(ROBUST_PLACEMENT) --placement-deadband $(ROBUST_DEADBAND)";; \
	      lean) opts="--control pd --foot-placement $(ROBUST_PLACEMENT) --placement-deadband $(ROBUST_DEADBAND) --trunk-lean $(ROBUST_LEAN) --lean-deadband $(ROBUST_LEAN_DEADBAND)";; \
	      latch) opts="--control pd --foot-placement $(ROBUST_PLACEMENT) --placement-deadband $(ROBUST_DEADBAND) --trunk-lean $(ROBUST_LEAN) --lean-deadband $(ROBUST_LEAN_DEADBAND) --lean-rate $(ROBUST_LEAN_RATE)";; \
	      orbit) opts="--control pd --foot-placement $(ROBUST_ORBIT_PLACEMENT) --placement-deadband $(ROBUST_DEADBAND) --trunk-lean $(ROBUST_LEAN) --lean-deadband $(ROBUST_LEAN_DEADBAND) --lean-rate $(ROBUST_LEAN_RATE) --lean-orbit";; \
	      pd-time) opts="--control pd --index time";; \
	      *) opts="--control $$law";; esac; \
	    $(VENV)/bin/biped robustness $(ROBUST_OUT)/gaits/$$stem.csv $$opts --workers $(ROBUST_WORKERS) $(ROBUST_OPTS) \
	      --out $(ROBUST_OUT) --name $${stem}_$$law > $(ROBUST_OUT)/$${stem}_$$law.txt || exit $$?; \
	  done; done; done; done
	$(MAKE) robustness-summary ROBUST_OUT=$(ROBUST_OUT)

# the weakest push entries alone (benchmarks/push_entries.py: the envelope's own bisection) for the
# law lean, on the gaits make robustness solved: results/robustness/lean/KNEE_ss_v0.75_entries.json;
# ROBUST_SCAN (e.g. 4,8,12) also tries each entry at those impulses [N·s] (is survival monotone?)
# ROBUST_ENTRY_LAW=latch: the latched lean (--lean-rate ROBUST_LEAN_RATE), in results/robustness/latch;
# ROBUST_ENTRY_LAW=orbit: latch with --lean-orbit, in results/robustness/orbit (at ROBUST_PLACEMENT, as committed)
ROBUST_ENTRIES ?= backward@0,backward@0.25,forward@0.5
ROBUST_SCAN ?=
ROBUST_ENTRY_LAW ?= lean
ENTRY_RATE = $(if $(filter latch orbit,$(ROBUST_ENTRY_LAW)),--lean-rate $(ROBUST_LEAN_RATE),)$(if $(filter orbit,$(ROBUST_ENTRY_LAW)), --lean-orbit,)
robustness-entries: $(READY)
	mkdir -p $(ROBUST_OUT)/$(ROBUST_ENTRY_LAW)
	for knee in $(ROBUST_KNEES); do stem=$$(echo $$knee | tr A-Z a-z)_ss_v0.75; \
	  $(VENV)/bin/python benchmarks/push_entries.py $(ROBUST_OUT)/gaits/$$stem.csv --entries $(ROBUST_ENTRIES) \
	    --foot-placement $(ROBUST_PLACEMENT) --placement-deadband $(ROBUST_DEADBAND) --trunk-lean $(ROBUST_LEAN) \
	    --lean-deadband $(ROBUST_LEAN_DEADBAND) $(ENTRY_RATE) --workers $(ROBUST_WORKERS) --scan "$(ROBUST_SCAN)" --out $(ROBUST_OUT)/$(ROBUST_ENTRY_LAW)/$${stem}_entries.json \
	    > $(ROBUST_OUT)/$(ROBUST_ENTRY_LAW)/$${stem}_entries.txt || exit $$?; done

# single trials of the lean's entries at ROBUST_SCAN [N·s] (no bisection): KNEE_ss_v0.75_scan.json
robustness-scan: $(READY)
	mkdir -p $(ROBUST_OUT)/$(ROBUST_ENTRY_LAW)
	for knee in $(ROBUST_KNEES); do stem=$$(echo $$knee | tr A-Z a-z)_ss_v0.75; \
	  $(VENV)/bin/python benchmarks/push_entries.py $(ROBUST_OUT)/gaits/$$stem.csv --entries $(ROBUST_ENTRIES) \
	    --foot-placement $(ROBUST_PLACEMENT) --placement-deadband $(ROBUST_DEADBAND) --trunk-lean $(ROBUST_LEAN) \
	    --lean-deadband $(ROBUST_LEAN_DEADBAND) $(ENTRY_RATE) --workers $(ROBUST_WORKERS) --scan "$(ROBUST_SCAN)" --scan-only \
	    --out $(ROBUST_OUT)/$(ROBUST_ENTRY_LAW)/$${stem}_scan.json > $(ROBUST_OUT)/$(ROBUST_ENTRY_LAW)/$${stem}_scan.txt || exit $$?; done

# the plan's centre-of-pressure margin against the push envelope (docs/robustness.md): per margin
# M of ROBUST_COP_MARGINS [m], the ss gaits at 0.75 m/s solved with --cop-margin M and their push
# envelopes under PD and the band, in results/robustness/cop/M (margin 0: results/robustness itself)
ROBUST_COP_MARGINS ?= 0.05 0.07
robustness-cop: $(READY)
	for m in $(ROBUST_COP_MARGINS); do \
	  $(MAKE) robustness ROBUST_SPEEDS=0.75 ROBUST_GAITS=ss ROBUST_LAWS="pd band" ROBUST_OPTS=--pushes-only \
	    ROBUST_SOLVE_OPTS="--cop-margin $$m" ROBUST_OUT=$(ROBUST_OUT)/cop/$$m || exit $$?; done

robustness-summary: $(READY)
	$(PY) -c "from biped.robustness.report import write_summary; print(write_summary('$(ROBUST_OUT)'))"

# slopes and stairs (issue 20, results/terrain, docs/terrain.md): per gait and ground one
# `biped compare` at 0.75 m/s (CK torque, RK torque and joint torque; its rows, figures and
# chronophotographies on the ground in results/terrain/GAIT/GROUND), a free step on the
# TERRAIN_FREE grounds (results/terrain/free-step), the ss torque gaits of both knees walked
# 10 steps in MuJoCo on the TERRAIN_REPLAY grounds (results/terrain/replay), then summary.csv
# and cost_vs_terrain.png.
# A row that does not converge or verify stays a row (exit 1 or 3 goes on); bad input stops.
# A subset, e.g.  make terrain TERRAIN_GAITS=ss TERRAIN_GROUNDS="slope10 stair0.1"
TERRAIN_GAITS ?= ss heel-toe
TERRAIN_GROUNDS ?= level slope-10 slope-5 slope5 slope10 stair-0.15 stair-0.1 stair0.1 stair0.15
TERRAIN_FREE ?= level slope10 stair0.1
TERRAIN_REPLAY ?= slope10 stair0.1
TERRAIN_OUT ?= results/terrain
# processes per `biped compare` (its three criteria are independent solves; rows do not depend on it)
TERRAIN_WORKERS ?= 1
terrain: $(READY)
	for gait in $(TERRAIN_GAITS); do for g in $(TERRAIN_GROUNDS); do \
	  opt=$$(echo $$g | sed 's/^level$$//; s/^slope/--slope /; s/^stair/--stair /'); mkdir -p $(TERRAIN_OUT)/$$gait; \
	  $(VENV)/bin/biped compare --gait $$gait $$opt --speeds 0.75 --figure-speed 0.75 --workers $(TERRAIN_WORKERS) \
	    --out $(TERRAIN_OUT)/$$gait/$$g > $(TERRAIN_OUT)/$$gait/$$g.txt 2>&1; \
	  rc=$$?; [ $$rc -ne 2 ] && [ $$rc -le 3 ] || exit $$rc; \
	done; done
	mkdir -p $(TERRAIN_OUT)/free-step
	for g in $(TERRAIN_FREE); do for knee in CK RK; do \
	  opt=$$(echo $$g | sed 's/^level$$//; s/^slope/--slope /; s/^stair/--stair /'); \
	  $(VENV)/bin/biped solve --knee $$knee --gait ss $$opt --step free --out $(TERRAIN_OUT)/free-step \
	    --name $${knee}_ss_$$g > $(TERRAIN_OUT)/free-step/$${knee}_ss_$$g.txt 2>&1; \
	  rc=$$?; [ $$rc -ne 2 ] && [ $$rc -le 3 ] || exit $$rc; \
	done; done
	mkdir -p $(TERRAIN_OUT)/replay
	for g in $(TERRAIN_REPLAY); do for knee in CK RK; do \
	  csv=$(TERRAIN_OUT)/ss/$$g/trajectories/$${knee}_torque_ss_v0.75.csv; [ -f $$csv ] || continue; \
	  $(VENV)/bin/biped replay $$csv --steps 10 --out $(TERRAIN_OUT)/replay --name $${knee}_ss_$$g \
	    > $(TERRAIN_OUT)/replay/$${knee}_ss_$$g.txt 2>&1; \
	  rc=$$?; [ $$rc -le 1 ] || exit $$rc; \
	done; done
	$(PY) -c "from biped.studies.terrain import write_summary; print(write_summary('$(TERRAIN_OUT)'))"


# gait discovery (docs/discovery.md): every contact sequence of 1 to 3 phases screened on a
# 12-interval mesh at 0.75, 1.5 and 2.5 m/s for CK and RK, the 3 cheapest per speed and knee
# solved and verified on the default mesh (results/gaits/discovery; budget 60 min on 2 cores).
# CPU bound (docs/discovery.md): 122 screens <= 27 s, 18 refinements <= 75 s: <= 78 min
DISCOVER_OUT ?= results/gaits/discovery
DISCOVER_PHASES ?= 3
discover: $(READY)
	rm -rf $(DISCOVER_OUT)
	$(VENV)/bin/biped discover --speeds 0.75,1.5,2.5 --knees CK,RK --phases $(DISCOVER_PHASES) --screen-intervals 12 \
	  --screen-max-time 3 --refine-best 3 --refine-max-time 75 --workers 2 --out $(DISCOVER_OUT)

# gait files without a seed (benchmarks/gaits): the automatic seed against the kinematic starts
# alone, CK and RK, verified; the table, trajectories and figures in results/noseed
noseed: $(READY)
	$(PY) benchmarks/noseed_gaits.py --baseline-max-cpu 20 --out results/noseed

# the suite on every core (pytest-xdist; TEST_WORKERS=0 runs it in one process), a file per
# worker at a time so that a file's module fixtures (a solved gait, a replay) are built once
TEST_WORKERS ?= auto
# in the order of tests/conftest.py (the longest files first, by tests/durations.json)
PYTEST = $(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder
test: $(READY)
	$(PYTEST)

test-fast: $(READY)
	$(PYTEST) -m "not slow"

# the full suite, its seconds per file written to tests/durations.json (the order of `make test`)
test-durations: $(READY)
	BIPED_TEST_DURATIONS=tests/durations.json $(PYTEST)

# the default solve (CK and RK, warm and cold cache, medians of 5) and `make run` (median of 3)
bench: $(READY)
	$(PY) benchmarks/bench_solve.py
	$(PY) benchmarks/bench_run.py

# after a deliberate upgrade in .venv and a passing `make test`: pin what was tested
constraints: $(READY)
	{ sed -n '/^#/p' constraints.txt; $(PY) -m pip freeze --exclude-editable; } > constraints.txt.new
	mv constraints.txt.new constraints.txt

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info
	find $(PACKAGES) -name __pycache__ -prune -exec rm -rf {} +
