#!/usr/bin/env bash
# Mutation testing (cargo-mutants) of hopper-core's integrator, dynamics, eq. 5's hip target,
# simulator and learners (the Q-matrix and the feedback one):
# each mutant is one small deliberate bug; a mutant the tests do not catch is a gap in the tests.
#
# The full set is about 1500 mutants, several hours on 2 cores, so by default this runs one
# round-robin shard (every 6th mutant, about an hour on 2 busy cores). Arguments go to
# cargo-mutants and replace the default shard, e.g.
#   scripts/mutants.sh --shard 1/6                     # the next sixth
#   scripts/mutants.sh --shard 0/1                     # everything
#   scripts/mutants.sh --iterate                       # retest only the last run's survivors
#   scripts/mutants.sh -f crates/hopper-core/src/ode/events.rs --shard 0/1
# Results go to mutants.out/ (caught.txt, missed.txt, timeout.txt, unviable.txt).
# Needs: cargo install cargo-mutants --locked; cargo-nextest.
set -euo pipefail
cd "$(dirname "$0")/.."

args=("$@")
[[ $# -eq 0 ]] && args=(--shard 0/6)

# Only hopper-core's tests run: the servo codec property tests, most of the workspace's test time,
# are in hopper-servo, which these files are not part of.
exec cargo mutants -p hopper-core --test-tool nextest --jobs 1 --sharding round-robin \
  --timeout 30 --build-timeout 300 \
  -f 'crates/hopper-core/src/ode/*.rs' -f crates/hopper-core/src/dynamics.rs \
  -f 'crates/hopper-core/src/sim/*.rs' -f 'crates/hopper-core/src/learn/*.rs' \
  -f crates/hopper-core/src/hip.rs \
  "${args[@]}"
