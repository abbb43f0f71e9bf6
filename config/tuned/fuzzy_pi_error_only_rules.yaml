# Rules of fuzzy_pi_error_only: config/fuzzy_rules.yaml with the knobs of the study `default`, trial 2.
set_names: [NL, NS, ZO, PS, PL]
conjunction: min
inputs:
  s:
    signal: error
    universe:
      x: [-0.08174082012622383, 0.08174082012622383]
      z: [-0.16570823570858229, 0.16570823570858229]
  s_dot:
    signal: momentum_change
    filter_time_constant: 0.2
    universe: [-0.0005, 0.0005]
rules:
- [NL, NL, NS, PS, PL]
- [NL, NS, ZO, ZO, PL]
- [NL, ZO, ZO, ZO, PL]
- [NL, ZO, ZO, PS, PL]
- [NL, NS, PS, PL, PL]
outputs:
  kp_x: [1.920325019115906, 2.0470327109757758, 2.1737404028356457, 2.3171690549669672,
    2.4605977070982883]
  ki_x: [0.287616915051439, 0.30659457512629557, 0.32557223520115214, 0.34705427914962333,
    0.3685363230980945]
  kp_z: [2.125451924514317, 2.265694385990091, 2.405936847465865, 2.5646863829186506,
    2.723435918371436]
  ki_z: [0.48403888916029536, 0.5159769464190361, 0.547915003677777, 0.5840677615496531,
    0.6202205194215292]
