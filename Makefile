# tams_pour: make demo | make test  (both do all set-up on a fresh Debian 12 machine)
SHELL := /bin/bash
.DEFAULT_GOAL := help
ONCE ?=

.PHONY: help setup build test test-fast lint test-lint test-core test-ros demo bench screenshot clean

help:
	@echo "make demo      set up, build and run the demo (ONCE=1: exit when done)"
	@echo "make test      set up, build and run every test"
	@echo "make test-fast the tests without a master and under ~5 s each (after a build)"
	@echo "make lint      ruff, mypy, ESLint, the page's node tests (no build needed)"
	@echo "make setup     Debian packages + PyPI venv (idempotent)"
	@echo "make build     catkin workspace in .ws/"
	@echo "make bench     benchmarks in bench/"
	@echo "make screenshot  rviz under Xvfb -> docs/cell.png, docs/analysis.png; the page -> docs/web.png"

setup:
	@tools/setup.sh

build: setup
	@tools/build.sh

test: build
	@tools/run_tests.sh

test-fast:            # the edit-run loop: no master, no slow test, no set-up (after a build)
	@[ -d .ws/devel ] || { echo "make test-fast: build first (make build)"; exit 1; }
	@tools/run_tests.sh fast

lint: test-lint

test-lint: setup      # the gate needs the venv and npm packages, not a build
	@tools/run_tests.sh lint

test-core: build
	@tools/run_tests.sh core

test-ros: build
	@tools/run_tests.sh ros

demo: build
	@./env.sh rosrun tams_pour demo $(if $(ONCE),--once)

screenshot: build
	@tools/screenshot.sh docs/cell.png sim.launch
	@[ -f .cache/trajectories.bag ] || ./env.sh rosrun tams_pour demo --once
	@SCREENSHOT_WAIT=8 SCREENSHOT_THEN='rosrun tams_pour analyzer --configs 1 2 3 --max-distance 0.5 --color direction' \
	  tools/screenshot.sh docs/analysis.png analysis.launch trajectories:=$(CURDIR)/.cache/trajectories.bag
	@WEB_SCREENSHOT=$(CURDIR)/docs/web.png ./env.sh rostest tams_pour web_page.test >/dev/null && echo "screenshot: docs/web.png"

bench: build
	@for b in bench/*.py; do echo "== $$b"; ./env.sh python3 $$b || exit 1; done

clean:
	rm -rf .ws
