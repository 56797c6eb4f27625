"""Gymnasium environments: rest-to-rest positioning of the hub of the flexible rotating beam.

`config` (typed env configs), `randomize` (per-episode draws), `noise`, `rewards`, `plant` (B
beams on driven hubs, one zero-order-hold interval at a time), `core` (B episodes: reset, step,
observation, reward, termination, metrics), `kernels` (its compiled pieces), `env` and
`vector_env` (the Gymnasium classes), `render`, and `registration` (ids, presets, time limits).
Built on `rotbeam_env.simulate` and `rotbeam_env.solver`; evaluated by `rotbeam_env.evaluate`.
"""
