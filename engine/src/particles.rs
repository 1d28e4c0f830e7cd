//! Particle state, struct-of-arrays, with stable ids (`docs/architecture.md#state-ownership`).
//!
//! State that an effect needs is allocated only when the effect is on: `thermal` is `None`
//! without heat transfer, `heating` is `None` unless `track_heating = "yes"`, `attrition` is `None` without
//! `history/attrition`, `compaction` is `None` without `history/powder`, `breakage` is
//! `None` without `hertz/fragmentation/bruchmueller`.

use crate::laws::V3;
use serde::{Deserialize, Serialize};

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
    /// Particle ids, stable over the run.
    pub id: Vec<u64>,
    /// Centre positions (m).
    pub x: Vec<V3>,
    /// Translational velocities (m/s).
    pub v: Vec<V3>,
    /// Angular velocities (rad/s).
    pub omega: Vec<V3>,
    /// Forces of the step (N).
    pub force: Vec<V3>,
    /// Torques of the step (N m).
    pub torque: Vec<V3>,
    /// Radii (m); 0 for a particle retired after leaving the domain.
    pub radius: Vec<f64>,
    /// Masses, 4/3 π R³ ρ (kg).
    pub mass: Vec<f64>,
    /// Moment of inertia of a solid sphere, 2/5 m R² (kg m²).
    pub inertia: Vec<f64>,
    /// 1/m and 1/I, so that the integrator multiplies instead of dividing.
    pub inv_mass: Vec<f64>,
    /// 1/I (1/(kg m²)).
    pub inv_inertia: Vec<f64>,
    /// Material index of each particle.
    pub material: Vec<u16>,
    /// Temperatures and heat accumulators, with heat transfer.
    pub thermal: Option<ParticleThermal>,
    /// The six accumulated energies of `track_heating` (J), in the order of
    /// `docs/physics.md#tracking-columns`.
    pub heating: Option<Vec<[f64; 6]>>,
    /// The mass worn off each particle so far (kg), only with `history/attrition`.
    pub attrition: Option<Vec<f64>>,
    /// The compaction state α of each particle (–), only with `history/powder`.
    pub compaction: Option<Vec<f64>>,
    /// The breakage state of each particle, only with `hertz/fragmentation/bruchmueller`.
    pub breakage: Option<Vec<crate::laws::fragmentation::BreakState>>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.id.len()
    }
    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Whether the state of the same effects is present as in `other` (heat transfer,
    /// tracked heating, attrition, compaction, breakage).
    pub(crate) fn same_effects(&self, other: &Particles) -> bool {
        self.thermal.is_some() == other.thermal.is_some()
            && self.heating.is_some() == other.heating.is_some()
            && self.attrition.is_some() == other.attrition.is_some()
            && self.compaction.is_some() == other.compaction.is_some()
            && self.breakage.is_some() == other.breakage.is_some()
    }

    /// Whether every array, those of the effects that are on included, has one entry per
    /// particle.
    pub(crate) fn lengths_agree(&self) -> bool {
        let n = self.len();
        let thermal = self.thermal.as_ref().map_or(vec![], |t| {
            vec![
                t.temperature.len(),
                t.capacity.len(),
                t.dq.len(),
                t.conductance.len(),
            ]
        });
        [
            self.x.len(),
            self.v.len(),
            self.omega.len(),
            self.force.len(),
            self.torque.len(),
            self.radius.len(),
            self.mass.len(),
            self.inertia.len(),
            self.inv_mass.len(),
            self.inv_inertia.len(),
            self.material.len(),
            self.heating.as_ref().map_or(n, |h| h.len()),
            self.attrition.as_ref().map_or(n, |h| h.len()),
            self.compaction.as_ref().map_or(n, |h| h.len()),
            self.breakage.as_ref().map_or(n, |h| h.len()),
        ]
        .iter()
        .chain(&thermal)
        .all(|&l| l == n)
    }

    /// Room for `n` more particles in every array that [`Particles::len`] counts (the
    /// set-up reserves its insertions' count at once rather than growing the arrays by
    /// doubling, which can leave nearly half of each unused).
    pub fn reserve(&mut self, n: usize) {
        self.id.reserve_exact(n);
        self.x.reserve_exact(n);
        self.v.reserve_exact(n);
        self.omega.reserve_exact(n);
        self.force.reserve_exact(n);
        self.torque.reserve_exact(n);
        self.radius.reserve_exact(n);
        self.mass.reserve_exact(n);
        self.inertia.reserve_exact(n);
        self.inv_mass.reserve_exact(n);
        self.inv_inertia.reserve_exact(n);
        self.material.reserve_exact(n);
    }

    /// The particles at the indices `order`, in that order, as a new set (what
    /// [`Particles::permute`] of a copy gives, without copying the others first). Every
    /// field is named, so a new per-particle field does not compile until it is here.
    pub fn picked(&self, order: &[u32]) -> Particles {
        fn g<T: Copy>(v: &[T], order: &[u32]) -> Vec<T> {
            order.iter().map(|&k| v[k as usize]).collect()
        }
        Particles {
            id: g(&self.id, order),
            x: g(&self.x, order),
            v: g(&self.v, order),
            omega: g(&self.omega, order),
            force: g(&self.force, order),
            torque: g(&self.torque, order),
            radius: g(&self.radius, order),
            mass: g(&self.mass, order),
            inertia: g(&self.inertia, order),
            inv_mass: g(&self.inv_mass, order),
            inv_inertia: g(&self.inv_inertia, order),
            material: g(&self.material, order),
            thermal: self.thermal.as_ref().map(|t| ParticleThermal {
                temperature: g(&t.temperature, order),
                capacity: g(&t.capacity, order),
                dq: g(&t.dq, order),
                conductance: g(&t.conductance, order),
            }),
            heating: self.heating.as_deref().map(|h| g(h, order)),
            attrition: self.attrition.as_deref().map(|h| g(h, order)),
            compaction: self.compaction.as_deref().map(|h| g(h, order)),
            breakage: self.breakage.as_deref().map(|h| g(h, order)),
        }
    }

    /// Reorder (and drop) particles: the new particle k is the old `order[k]`.
    pub fn permute(&mut self, order: &[u32]) {
        // the arrays in parallel, each gathered by one task: a build is a serial stretch of
        // the run otherwise (each gather is a copy, the same for any thread count). One
        // task per array rather than each array split over the threads: one fork-join
        // instead of one per array (up to 17), and the wall stage's reordering runs beside
        // it (see `Simulation::rebuild`)
        fn take<'s, T: Copy + Send + Sync + 's>(
            s: &rayon::Scope<'s>,
            v: &'s mut Vec<T>,
            order: &'s [u32],
        ) {
            s.spawn(move |_| *v = order.iter().map(|&k| v[k as usize]).collect());
        }
        rayon::scope(|s| {
            take(s, &mut self.id, order);
            take(s, &mut self.x, order);
            take(s, &mut self.v, order);
            take(s, &mut self.omega, order);
            take(s, &mut self.force, order);
            take(s, &mut self.torque, order);
            take(s, &mut self.radius, order);
            take(s, &mut self.mass, order);
            take(s, &mut self.inertia, order);
            take(s, &mut self.inv_mass, order);
            take(s, &mut self.inv_inertia, order);
            take(s, &mut self.material, order);
            if let Some(t) = &mut self.thermal {
                take(s, &mut t.temperature, order);
                take(s, &mut t.capacity, order);
                take(s, &mut t.dq, order);
                take(s, &mut t.conductance, order);
            }
            if let Some(h) = &mut self.heating {
                take(s, h, order);
            }
            if let Some(w) = &mut self.attrition {
                take(s, w, order);
            }
            if let Some(a) = &mut self.compaction {
                take(s, a, order);
            }
            if let Some(b) = &mut self.breakage {
                take(s, b, order);
            }
        });
    }

    /// Append a copy of particle `k` carrying the share `f` of its extensive quantities
    /// (mass, heat capacity, the step's heat and conductance, the tracked energies, the
    /// worn mass, the force and torque; the temperature and the breakage state as they
    /// are): the start of a fragment, whose id, position, motion and size the caller sets.
    /// Returns its index.
    pub fn push_share(&mut self, k: usize, f: f64) -> usize {
        self.id.push(self.id[k]);
        self.x.push(self.x[k]);
        self.v.push(self.v[k]);
        self.omega.push(self.omega[k]);
        self.force.push(self.force[k] * f);
        self.torque.push(self.torque[k] * f);
        self.radius.push(self.radius[k]);
        self.mass.push(self.mass[k] * f);
        self.inertia.push(self.inertia[k] * f);
        self.inv_mass.push(self.inv_mass[k] / f);
        self.inv_inertia.push(self.inv_inertia[k] / f);
        self.material.push(self.material[k]);
        if let Some(t) = &mut self.thermal {
            t.temperature.push(t.temperature[k]);
            t.capacity.push(t.capacity[k] * f);
            t.dq.push(t.dq[k] * f);
            t.conductance.push(t.conductance[k] * f);
        }
        if let Some(h) = &mut self.heating {
            h.push(h[k].map(|e| e * f));
        }
        if let Some(w) = &mut self.attrition {
            w.push(w[k] * f);
        }
        if let Some(b) = &mut self.breakage {
            b.push(b[k]);
        }
        // the compaction state is intensive: a fragment keeps its parent's
        if let Some(a) = &mut self.compaction {
            a.push(a[k]);
        }
        self.id.len() - 1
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

/// What the time-step and thermal analyses need of the particles, by material: the
/// smallest and largest radius, the count, and the largest initial speed. Taken from the
/// particles themselves, or from the case's explicit particles and insertions before any
/// is inserted (the radius bounds a distribution can draw), so that a case the analysis
/// refuses is refused before the insertion's work.
#[derive(Debug, Clone, PartialEq)]
pub struct ParticleSizes {
    /// Smallest radius per material (m).
    pub rmin: Vec<f64>,
    /// Largest radius per material (m).
    pub rmax: Vec<f64>,
    /// Number of particles per material.
    pub count: Vec<usize>,
    /// Largest initial speed (m/s).
    pub v_max: f64,
    /// Whether the particles carry heat (heat transfer on).
    pub thermal: bool,
}

impl ParticleSizes {
    /// No particles of `materials` materials.
    pub fn empty(materials: usize, thermal: bool) -> Self {
        ParticleSizes {
            rmin: vec![f64::INFINITY; materials],
            rmax: vec![0.0; materials],
            count: vec![0; materials],
            v_max: 0.0,
            thermal,
        }
    }

    /// Add `count` particles of material `m` with radii in `[r_lo, r_hi]` and speed `v`.
    pub fn add(&mut self, m: usize, r_lo: f64, r_hi: f64, count: usize, v: f64) {
        if count == 0 {
            return;
        }
        self.rmin[m] = self.rmin[m].min(r_lo);
        self.rmax[m] = self.rmax[m].max(r_hi);
        self.count[m] += count;
        self.v_max = self.v_max.max(v);
    }

    /// The summary of `p` (materials `0..materials`).
    pub fn of(p: &Particles, materials: usize) -> Self {
        let mut s = Self::empty(materials, p.thermal.is_some());
        for k in 0..p.len() {
            let r = p.radius[k];
            s.add(p.material[k] as usize, r, r, 1, p.v[k].norm());
        }
        s
    }
}
