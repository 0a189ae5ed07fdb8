# A seed x beta portfolio of the paper mode over a problem set (YAML works as well as TOML).
timeout_s: 30
planners: [paper]
settings:
  beta: [3, 5, 8]
  seed: [0, 1, 2, 3]
  max_nodes: [100000]
problems:
  - set: ipc
    glob: ["../../../shared/benchmarks/*/*.pddl", "../../shared/benchmarks/*/*.pddl"]
