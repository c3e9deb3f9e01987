"""Experiments: drivers that generate and score grasps end to end, above `grasps` and `metrics`.

- `score`: score generate folders and grasp datasets into one report (`regiongrasp metrics OUTDIR`).
- `dataset`: a grasp dataset folder (made by `regiongrasp synth`) as run folders to score.
- `benchmark`, `benchmark_generate`, `benchmark_score`, `benchmark_table`, `benchmark_run`: the
  benchmark on a split of the object library, in the layout of the paper's Table 1
  (`regiongrasp metrics --benchmark SPLIT`; `benchmark_run.run_benchmark`).

This package may import grasps, metrics, synth, objects and below; only `cli` imports it.
Nothing heavy is loaded here.
"""
