#!/bin/bash
# Fitting A/B on the real test tables and airplanes, surface truth: regularisers aimed at the fitted ghost.
cd "$(dirname "$0")/../../.."  # the repository root; CACHE: a cache from splice data prepare --distance-grids
CACHE=${CACHE:-cache/sdf}
KEYS="psb_145 psb_150 psb_155 psb_160 psb_65 psb_70 psb_75 psb_80"
run() {  # name, then --set arguments
  name=$1; shift
  .venv/bin/python benchmarks/fitting.py --data "$CACHE" --seconds 30 --keys $KEYS --truth surface "$@" > docs/fitting/ab_december20/$name.json 2> docs/fitting/ab_december20/$name.log
}
run base
run z_prior_0.1 --set z_prior_weight=0.1
run moved_share_0.8 --set moved_share=0.8
run attention_0.1 --set attention_weight=0.1

