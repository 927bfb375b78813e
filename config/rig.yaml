# The rotor-bearing rig of Kulesza & Sawicki (2011), section 7, in the general rotor
# description (docs/rotor_description.md). Every number marked "paper" is from the paper's
# text; the node layout (disk, bearings, probes) is not in the text (its Figure 5 is missing)
# and was chosen by the search in docs/layout_search.md so that the first two forward critical
# speeds match the paper's 37.05 Hz and 229.05 Hz. Node numbers are 1-based (nodes 1..32,
# elements 1..31).
rig:
  materials:
    steel:
      youngs_modulus_pa: 201.1e9      # paper
      poisson_ratio: 0.3              # paper
      density_kg_per_m3: 7850.0       # paper
  shaft:
    shear_deformation: true
    sections:                         # one uniform solid shaft
      - length_m: 0.6914              # paper
        outer_diameter_m: 0.015875    # paper
        material: steel
        n_elements: 31                # paper
  disks:
    - node: 20                        # layout search (z = 0.424 m)
      outer_diameter_m: 0.127         # paper
      thickness_m: 0.031              # paper
      material: steel
      unbalance_eccentricity_m: 1.0e-3  # paper ("epsilon = 1e-3 m")
      unbalance_phase_rad: 0.0
  bearings:                           # paper: kb = 3.4e6 N/m, db = 10 N s/m
    - {node: 8, stiffness_n_per_m: 3.4e6, damping_n_s_per_m: 10.0}   # layout search
    - {node: 32, stiffness_n_per_m: 3.4e6, damping_n_s_per_m: 10.0}  # layout search
  exciters:
    - {name: amb, node: 12}           # paper: the AMB at node 12
  probes:                             # y1, y2 | y3, y4 | y5, y6 (x horizontal, y vertical);
                                      # one or more pairs: y1..y{2P}
    - {name: bearing_1, node: 9}      # layout search: inboard next to bearing 1
    - {name: amb, node: 12}           # at the AMB
    - {name: bearing_2, node: 31}     # layout search: inboard next to bearing 2
  damping:
    rayleigh_mass_per_s: 0.0
    rayleigh_stiffness_s: 0.0
  speed_hz: 27.0                      # paper: 1620 rpm
  gravity_m_per_s2: 9.81
