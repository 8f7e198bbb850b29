"""The parameter keys of the core, as `demps._core.parameter_table()` and
`scheme_presets()` declare them: `Params::KEYS` in crates/demps-core/src/params.rs,
the one place a key and its default are written. `demps.params` takes the type,
choices and default of these case keys from here; `Case.sim_params` sends them.

Generated from the compiled core by `python -m demps.reference`; do not edit
(tests/test_scheme_presets.py fails when this differs from the core)."""

from math import inf  # noqa: F401 - a default may be infinite

#: key, case_key (None: computed by the front), type, choices, default_from
#: ("required", "preset": from SCHEMES, "fixed": `default`), default
KEYS = [
    {'key': 'scheme', 'case_key': 'scheme.name', 'type': 'str', 'choices': ('paper', 'modern'), 'default_from': 'fixed', 'default': 'modern'},
    {'key': 'l0', 'case_key': 'particles.l0', 'type': 'float', 'choices': None, 'default_from': 'required', 'default': None},
    {'key': 'gravity', 'case_key': 'physics.gravity', 'type': 'vector', 'choices': None, 'default_from': 'required', 'default': None},
    {'key': 'dt', 'case_key': 'time.dt', 'type': 'float', 'choices': None, 'default_from': 'required', 'default': None},
    {'key': 'adaptive_dt', 'case_key': 'time.adaptive', 'type': 'bool', 'choices': None, 'default_from': 'fixed', 'default': False},
    {'key': 'courant_max', 'case_key': 'time.courant_max', 'type': 'float', 'choices': None, 'default_from': 'fixed', 'default': 0.2},
    {'key': 'dt_min', 'case_key': 'time.dt_min', 'type': 'float', 'choices': None, 'default_from': 'required', 'default': None},
    {'key': 'dt_max', 'case_key': 'time.dt_max', 'type': 'float', 'choices': None, 'default_from': 'required', 'default': None},
    {'key': 're_number_density', 'case_key': 'scheme.re_number_density', 'type': 'float', 'choices': None, 'default_from': 'preset', 'default': None},
    {'key': 're_laplacian', 'case_key': 'scheme.re_laplacian', 'type': 'float', 'choices': None, 'default_from': 'preset', 'default': None},
    {'key': 'surface_beta', 'case_key': 'scheme.surface_beta', 'type': 'float', 'choices': None, 'default_from': 'preset', 'default': None},
    {'key': 'collision_distance', 'case_key': 'scheme.collision_distance', 'type': 'float', 'choices': None, 'default_from': 'preset', 'default': None},
    {'key': 'collision_restitution', 'case_key': 'scheme.collision_restitution', 'type': 'float', 'choices': None, 'default_from': 'preset', 'default': None},
    {'key': 'preconditioner', 'case_key': 'scheme.preconditioner', 'type': 'str', 'choices': ('auto', 'ic0', 'jacobi', 'amg'), 'default_from': 'fixed', 'default': 'auto'},
    {'key': 'ppe_tolerance', 'case_key': 'scheme.ppe_tolerance', 'type': 'float', 'choices': None, 'default_from': 'fixed', 'default': 1e-08},
    {'key': 'ppe_max_iterations', 'case_key': 'scheme.ppe_max_iterations', 'type': 'int', 'choices': None, 'default_from': 'fixed', 'default': 1000},
    {'key': 'amg_rebuild_interval', 'case_key': 'scheme.amg_rebuild_interval', 'type': 'int', 'choices': None, 'default_from': 'fixed', 'default': 20},
    {'key': 'compressibility', 'case_key': 'scheme.compressibility', 'type': 'float', 'choices': None, 'default_from': 'preset', 'default': None},
    {'key': 'source_relaxation', 'case_key': 'scheme.source_relaxation', 'type': 'float', 'choices': None, 'default_from': 'preset', 'default': None},
    {'key': 'clamp_negative_pressure', 'case_key': 'scheme.clamp_negative_pressure', 'type': 'bool', 'choices': None, 'default_from': 'preset', 'default': None},
    {'key': 'neighbour_skin', 'case_key': 'scheme.neighbour_skin', 'type': 'float', 'choices': None, 'default_from': 'preset', 'default': None},
    {'key': 'surface_asymmetry', 'case_key': 'scheme.surface_asymmetry', 'type': 'float', 'choices': None, 'default_from': 'preset', 'default': None},
    {'key': 'shifting', 'case_key': 'scheme.shifting', 'type': 'float', 'choices': None, 'default_from': 'preset', 'default': None},
    {'key': 'gradient_correction', 'case_key': 'scheme.gradient_correction', 'type': 'bool', 'choices': None, 'default_from': 'preset', 'default': None},
    {'key': 'source', 'case_key': 'scheme.source', 'type': 'str', 'choices': ('number_density', 'mixed'), 'default_from': 'preset', 'default': None},
    {'key': 'gradient', 'case_key': 'scheme.gradient', 'type': 'str', 'choices': ('minimum_pressure', 'cmps'), 'default_from': 'preset', 'default': None},
    {'key': 'laplacian', 'case_key': 'scheme.laplacian', 'type': 'str', 'choices': ('standard', 'higher_order'), 'default_from': 'preset', 'default': None},
    {'key': 'surface', 'case_key': 'scheme.surface', 'type': 'str', 'choices': ('number_density', 'asymmetry'), 'default_from': 'preset', 'default': None},
    {'key': 'surface_condition', 'case_key': 'scheme.surface_condition', 'type': 'str', 'choices': ('particle', 'ghost'), 'default_from': 'preset', 'default': None},
    {'key': 'pair_density', 'case_key': 'scheme.pair_density', 'type': 'str', 'choices': ('arithmetic', 'harmonic'), 'default_from': 'preset', 'default': None},
    {'key': 'reorder_interval', 'case_key': 'scheme.reorder_interval', 'type': 'int', 'choices': None, 'default_from': 'fixed', 'default': 0},
    {'key': 'domain_min', 'case_key': None, 'type': 'vector', 'choices': None, 'default_from': 'required', 'default': None},
    {'key': 'domain_max', 'case_key': None, 'type': 'vector', 'choices': None, 'default_from': 'required', 'default': None},
    {'key': 'escape_height', 'case_key': None, 'type': 'float', 'choices': None, 'default_from': 'fixed', 'default': inf},
]

#: The value of every "preset" key in each scheme preset.
PRESETS = {
    'paper': {
        're_number_density': 2.1,
        're_laplacian': 4.0,
        'surface_beta': 0.97,
        'collision_distance': 0.5,
        'collision_restitution': 0.2,
        'compressibility': 4.5e-10,
        'source_relaxation': 0.2,
        'clamp_negative_pressure': True,
        'neighbour_skin': 0.5,
        'surface_asymmetry': 0.2,
        'shifting': 0.0,
        'gradient_correction': False,
        'source': 'number_density',
        'gradient': 'minimum_pressure',
        'laplacian': 'standard',
        'surface': 'number_density',
        'surface_condition': 'particle',
        'pair_density': 'arithmetic',
    },
    'modern': {
        're_number_density': 2.1,
        're_laplacian': 3.1,
        'surface_beta': 0.97,
        'collision_distance': 0.5,
        'collision_restitution': 0.2,
        'compressibility': 0.0,
        'source_relaxation': 0.05,
        'clamp_negative_pressure': True,
        'neighbour_skin': 0.5,
        'surface_asymmetry': 0.2,
        'shifting': 0.01,
        'gradient_correction': True,
        'source': 'mixed',
        'gradient': 'minimum_pressure',
        'laplacian': 'standard',
        'surface': 'asymmetry',
        'surface_condition': 'ghost',
        'pair_density': 'arithmetic',
    },
}
