# exo-stack: the two commands of the README, plus the pieces they are made of.
.PHONY: setup demo test lint bench clean
SHELL := /bin/bash

setup:            ## create .venv, install the pinned wheels, build ros_ws (idempotent)
	@bash ros_ws/setup.sh

demo: setup       ## the main job: a simulated walking trial, recorded to a bag, with a summary
	@. ros_ws/env.sh && python ros_ws/scripts/demo.py $(ARGS)

lint: setup
	@. ros_ws/env.sh && ruff check .

test: setup lint  ## the whole test suite (unit, node and system tests)
	@. ros_ws/env.sh && python -m pytest $(ARGS)

clean:
	rm -rf ros_ws/build ros_ws/install ros_ws/log
