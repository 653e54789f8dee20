# e2e_lib.sh — shell helpers shared by the end-to-end scripts (tests/e2e) and the
# CLI benchmarks (tests/bench); sourced from the repository root, so it is not a
# test itself.
E2E_REPO=$(pwd)
BANDAI=bandai-namco-research-motiondataset/dataset-2

fail() { echo "FAIL: $*"; exit 1; }

# manifest_head: a training manifest's data root (MOCAP_DIR, absolute) and its Bandai-Namco target skeleton.
manifest_head() {
  printf 'data_root %s\ntarget %s\n' "$(cd "$MOCAP_DIR" && pwd)" "$BANDAI/dataset-2_walk_normal_001.bvh"
}

# small_manifest_head: manifest_head with the small test models' settings (at most 60 samples a primitive,
# GMMs of up to 2 components, seed 3) and their walk and pick actions.
small_manifest_head() {
  manifest_head
  printf '%s\n' "max_samples 60" "min_samples 3" "gmm_kmax 2" "seed 3" "action walk walk" "action pick reach"
}

# hdm05_source NAME FILES ACTION: a manifest source of HDM05 AMC clips (120 fps, each actor's ASF)
# retargeted to the Bandai-Namco skeleton.
hdm05_source() {
  cat <<SOURCE
source $1
  format amc
  files $2
  asf hdm05/asf/HDM_{2}.asf
  fps 120
  map $E2E_REPO/examples/models/hdm05_to_bandai.map
  action $3
SOURCE
}

# write_cell_plans DIR: plans for the pick-and-place cell that synthesise with walk, pick, place and
# wait: aisle.wi (walks only) and shelf.wi (its pick on line 3).
write_cell_plans() {
  cat > "$1/aisle.wi" <<'PLAN'
walk to the rack via the aisle.
walk to the workbench via the aisle facing the monitor.
PLAN
  cat > "$1/shelf.wi" <<'PLAN'
# a bolt from the middle to the top shelf
walk to the rack via the aisle.
pick the bolt M8 from the middle shelf.
put it on the top shelf.
walk to the entrance via the aisle.
wait 1 s.
PLAN
}

# write_station_plan DIR: bearing.wi, a plan for the screwing station that synthesises.
write_station_plan() {
  cat > "$1/bearing.wi" <<'PLAN'
walk to the assembly table via the aisle.
pick up the bearing with the right hand.
put it on the parts tray.
walk to the door.
PLAN
}
