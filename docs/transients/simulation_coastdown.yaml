# The simulated rig of the live coast-down run (docs/transients.md, Live): the packaged
# config/simulation.yaml (the 0.4 crack at element 16) with only what differs stated
# (`extends`: merged key by key over it).
extends: simulation.yaml
simulation:
  nuisances:
    preset: typical                   # the real-machine nuisances of the benchmark
    machine_seed: 11                  # the benchmark's machine (coastdown.MACHINE_SEED)
    seed: 500                         # a run of its own: other processes than the passes
