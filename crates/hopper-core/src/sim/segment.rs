//! One stretch of smooth dynamics between events: a contact state, a force-law regime, a motor
//! cycle and a ground level held fixed, with the guards that end it ([`super::guard`]).

use super::guard::{self, Guard, ALWAYS};
use crate::dynamics::{Contact, Drive, Eval, Model, Regime, DIM};
use crate::ode::{Direction, EventSet, EventSpec, HybridSystem, OdeSystem};
use crate::terrain::Terrain;

/// The smooth system between two events.
pub(crate) struct Segment<'a> {
    pub model: &'a Model,
    pub terrain: &'a Terrain,
    pub contact: Contact,
    pub regime: Regime,
    pub drive: Drive,
    /// Level index under the foot and its height, m.
    pub level: usize,
    pub ground: f64,
    /// Whether an apex ends the segment (the return map stops at the first apex).
    pub apex_terminal: bool,
}

impl Segment<'_> {
    #[inline]
    pub fn eval(&self, t: f64, y: &[f64; DIM]) -> Eval {
        self.model.eval(t, y, self.contact, &self.regime, &self.drive, self.ground)
    }

    /// Sets the level under the foot.
    pub fn set_level(&mut self, level: usize) {
        self.level = level;
        self.ground = self.terrain.level(level);
    }

    /// Guard `i` of the current contact state: those of [`ALWAYS`], then the contact's own.
    pub fn guard(&self, i: usize) -> &'static Guard {
        match i.checked_sub(ALWAYS.len()) {
            None => &ALWAYS[i],
            Some(j) => &guard::of_contact(self.contact)[j],
        }
    }
}

impl Segment<'_> {
    #[inline(always)]
    fn fill<const N: usize>(&self, out: &mut [f64], guards: &[Guard; N], e: &Eval, y: &[f64; DIM]) {
        for (o, g) in out.iter_mut().zip(guards) {
            *o = (g.value)(self, e, y);
        }
    }

    /// Every guard's value from one evaluation.
    #[inline(always)]
    fn fill_all(&self, out: &mut [f64], e: &Eval, y: &[f64; DIM]) {
        // Loops over constant tables, which the compiler unrolls into direct calls.
        let (always, own) = out.split_at_mut(ALWAYS.len());
        self.fill(always, &ALWAYS, e, y);
        match self.contact {
            Contact::Flight => self.fill(own, &guard::FLIGHT, e, y),
            Contact::Slide(_) => self.fill(own, &guard::SLIDE, e, y),
            Contact::Stick => self.fill(own, &guard::STICK, e, y),
        }
    }
}

impl OdeSystem<DIM> for Segment<'_> {
    #[inline]
    fn rhs(&self, t: f64, y: &[f64; DIM], dydt: &mut [f64; DIM]) {
        let e = self.eval(t, y);
        dydt[..4].copy_from_slice(&y[4..]);
        dydt[4..].copy_from_slice(&e.qdd);
    }
}

impl HybridSystem<DIM> for Segment<'_> {
    #[inline]
    fn rhs_and_events(&self, t: f64, y: &[f64; DIM], dydt: &mut [f64; DIM], events: &mut [f64]) {
        // The full evaluation holds every field the guards read, with the values
        // `Model::eval_guards` gives them (the servo torque it computes is read only under a
        // torque limit, where both compute it).
        let e = self.eval(t, y);
        dydt[..4].copy_from_slice(&y[4..]);
        dydt[4..].copy_from_slice(&e.qdd);
        self.fill_all(events, &e, y);
    }
}

impl EventSet<DIM> for Segment<'_> {
    fn len(&self) -> usize {
        ALWAYS.len() + guard::of_contact(self.contact).len()
    }

    fn spec(&self, i: usize) -> EventSpec {
        let passes = guard::apexes(self.contact) & (1 << i) != 0;
        EventSpec { direction: Direction::Falling, terminal: self.apex_terminal || !passes }
    }

    fn eval(&self, t: f64, y: &[f64; DIM], out: &mut [f64]) {
        let e = self.model.eval_guards(t, y, self.contact, &self.regime, &self.drive, self.ground);
        self.fill_all(out, &e, y);
    }
}
