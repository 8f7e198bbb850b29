//! Contact parameters of a solid material and of a pair of materials.
//!
//! Units (docs/physics.md, Conventions): in 2D a "disk" is a cylinder of unit depth, so
//! stiffnesses are N/m and dashpots N·s/m per metre of depth, and masses are
//! ρ V with V = l0² × 1 m.

use crate::error::{input_err, Result};

/// One material's spring–dashpot constants (Gotoh et al. 2003, eq. 23) and
/// the switches of its contact law.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactMaterial {
    /// k_n [N/m].
    pub normal_stiffness: f64,
    /// k_s [N/m].
    pub shear_stiffness: f64,
    /// η_n [N·s/m].
    pub normal_damping: f64,
    /// η_s [N·s/m].
    pub shear_damping: f64,
    /// Coulomb coefficient μ of non-cohesive contacts: |f_s| ≤ μ f_n.
    pub friction: f64,
    /// Contacts carry tension until eq. (24) breaks them.
    pub cohesion: bool,
    /// Break strain s of eq. (24): the bond breaks when the accumulated
    /// normal displacement ξ_n < −s (d_i + d_j)/2 (paper: 0.1).
    pub break_strain: f64,
    /// A non-cohesive contact never pulls: f_n = max(e_n + d_n, 0). Without
    /// it the dashpot pulls the grains together at the end of a collision.
    pub no_tension: bool,
}

impl ContactMaterial {
    /// The mud of Gotoh et al. (2003): k_n = 1e6 N/m, k_s = 1e5 N/m,
    /// η_n = 1e5 N·s/m, η_s = 1e4 N·s/m, cohesive with s = 0.1. The paper
    /// gives no friction; 0.5 applies only once a bond has broken.
    pub fn mud() -> Self {
        ContactMaterial {
            normal_stiffness: 1e6,
            shear_stiffness: 1e5,
            normal_damping: 1e5,
            shear_damping: 1e4,
            friction: 0.5,
            cohesion: true,
            break_strain: 0.1,
            no_tension: true,
        }
    }

    pub fn validate(&self, name: &str) -> Result<()> {
        for (field, v) in [
            ("normal_stiffness", self.normal_stiffness),
            ("shear_stiffness", self.shear_stiffness),
            ("normal_damping", self.normal_damping),
            ("shear_damping", self.shear_damping),
            ("friction", self.friction),
            ("break_strain", self.break_strain),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return input_err(&format!("{name}.{field}"), format!("= {v}: must be a finite number >= 0"));
            }
        }
        if self.normal_stiffness == 0.0 {
            return input_err(&format!("{name}.normal_stiffness"), "= 0: a contact needs a normal spring");
        }
        Ok(())
    }
}

/// The law between two materials: each constant is the mean of the two, a
/// contact is cohesive only if both materials are, and it is tension-free
/// if either asks for it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairLaw {
    pub kn: f64,
    pub ks: f64,
    pub eta_n: f64,
    pub eta_s: f64,
    pub friction: f64,
    pub cohesion: bool,
    pub break_strain: f64,
    pub no_tension: bool,
}

impl PairLaw {
    pub fn mix(a: &ContactMaterial, b: &ContactMaterial) -> Self {
        let m = |x: f64, y: f64| 0.5 * (x + y);
        PairLaw {
            kn: m(a.normal_stiffness, b.normal_stiffness),
            ks: m(a.shear_stiffness, b.shear_stiffness),
            eta_n: m(a.normal_damping, b.normal_damping),
            eta_s: m(a.shear_damping, b.shear_damping),
            friction: m(a.friction, b.friction),
            cohesion: a.cohesion && b.cohesion,
            break_strain: m(a.break_strain, b.break_strain),
            no_tension: a.no_tension || b.no_tension,
        }
    }
}

/// The laws of every pair of materials, looked up by index.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LawTable {
    n: usize,
    laws: Vec<PairLaw>,
}

impl LawTable {
    pub fn new(materials: &[ContactMaterial]) -> Self {
        let n = materials.len();
        let mut laws = Vec::with_capacity(n * n);
        for a in materials {
            for b in materials {
                laws.push(PairLaw::mix(a, b));
            }
        }
        LawTable { n, laws }
    }
    #[inline]
    pub fn get(&self, a: u16, b: u16) -> &PairLaw {
        &self.laws[a as usize * self.n + b as usize]
    }
    /// The position of the law of materials a and b in [`Self::as_slice`].
    #[inline]
    pub fn index(&self, a: u16, b: u16) -> u32 {
        (a as usize * self.n + b as usize) as u32
    }
    pub fn as_slice(&self) -> &[PairLaw] {
        &self.laws
    }
    pub fn len(&self) -> usize {
        self.n
    }
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }
}
