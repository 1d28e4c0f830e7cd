//! Particle state, struct-of-arrays, with stable ids (DESIGN.md §3).
//!
//! State that an effect needs is allocated only when the effect is on: `thermal` is `None`
//! without heat transfer, `heating` is `None` unless `track_heating = "yes"`.

use crate::laws::V3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Fewest particles per task of the parallel reordering at a neighbour build.
const GATHER_TASK: usize = 2048;

/// Per-particle thermal state (present only with `[enable_heat_transfer]`).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ParticleThermal {
    /// Temperature (K).
    pub temperature: Vec<f64>,
    /// Heat capacity m c (J/K).
    pub capacity: Vec<f64>,
    /// Heat received this step (J): conduction + heating share.
    pub dq: Vec<f64>,
    /// Σ h_c over the particle's contacts this step (W/K), for the stability check.
    pub conductance: Vec<f64>,
}

/// Split the first `len` entries (fewer if there are fewer) off the front of `s`: cuts the
/// struct-of-arrays into the per-task chunks of a parallel pass. An empty slice (state of an
/// effect that is off) gives empty chunks.
pub fn take_front<'a, T>(s: &mut &'a mut [T], len: usize) -> &'a mut [T] {
    let m = len.min(s.len());
    let (a, b) = std::mem::take(s).split_at_mut(m);
    *s = b;
    a
}

/// All particles. Index order changes at neighbour rebuilds (spatial sort, removal);
/// `id` is stable.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Particles {
    pub id: Vec<u64>,
    pub x: Vec<V3>,
    pub v: Vec<V3>,
    pub omega: Vec<V3>,
    pub force: Vec<V3>,
    pub torque: Vec<V3>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    /// Moment of inertia of a solid sphere, 2/5 m R² (kg m²).
    pub inertia: Vec<f64>,
    /// 1/m and 1/I, so that the integrator multiplies instead of dividing.
    pub inv_mass: Vec<f64>,
    pub inv_inertia: Vec<f64>,
    pub material: Vec<u16>,
    pub thermal: Option<ParticleThermal>,
    /// The six accumulated energies of `track_heating` (J), seed order (DESIGN.md §1.5).
    pub heating: Option<Vec<[f64; 6]>>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.id.len()
    }
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Reorder (and drop) particles: the new particle k is the old `order[k]`.
    pub fn permute(&mut self, order: &[u32]) {
        // in parallel: a build is a serial stretch of the run otherwise (each gather is
        // a copy, the same for any thread count)
        fn take<T: Copy + Send + Sync>(v: &mut Vec<T>, order: &[u32]) {
            let src = &*v;
            let out = order
                .par_iter()
                .with_min_len(GATHER_TASK)
                .map(|&k| src[k as usize])
                .collect();
            *v = out;
        }
        take(&mut self.id, order);
        take(&mut self.x, order);
        take(&mut self.v, order);
        take(&mut self.omega, order);
        take(&mut self.force, order);
        take(&mut self.torque, order);
        take(&mut self.radius, order);
        take(&mut self.mass, order);
        take(&mut self.inertia, order);
        take(&mut self.inv_mass, order);
        take(&mut self.inv_inertia, order);
        take(&mut self.material, order);
        if let Some(t) = &mut self.thermal {
            take(&mut t.temperature, order);
            take(&mut t.capacity, order);
            take(&mut t.dq, order);
            take(&mut t.conductance, order);
        }
        if let Some(h) = &mut self.heating {
            take(h, order);
        }
    }

    /// Translational + rotational kinetic energy (J), summed in index order.
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for k in 0..self.len() {
            e += 0.5 * self.mass[k] * self.v[k].norm_squared()
                + 0.5 * self.inertia[k] * self.omega[k].norm_squared();
        }
        e
    }

    /// Potential energy in gravity `g` relative to the origin, −Σ m g·x (J).
    pub fn potential_energy(&self, g: &V3) -> f64 {
        let mut e = 0.0;
        for k in 0..self.len() {
            e -= self.mass[k] * g.dot(&self.x[k]);
        }
        e
    }
}
