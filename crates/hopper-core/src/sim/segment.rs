//! One stretch of smooth dynamics between events: a contact state, a force-law regime, a motor
//! cycle and a ground level held fixed, with the guards that end it ([`super::guard`]).

use super::guard::{self, Guard, ALWAYS};
use crate::dynamics::{Contact, Drive, Eval, Model, Regime, DIM};
use crate::ode::{Direction, EventSet, EventSpec, OdeSystem};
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

    /// The guards watched in the current contact state, in the solver's order.
    fn guards(&self) -> impl Iterator<Item = &'static Guard> {
        ALWAYS.iter().chain(guard::of_contact(self.contact))
    }

    /// Guard `i` of the current contact state (`i` as the solver numbers events).
    pub fn guard(&self, i: usize) -> &'static Guard {
        self.guards().nth(i).expect("the solver numbers only the segment's guards")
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

impl EventSet<DIM> for Segment<'_> {
    fn len(&self) -> usize {
        ALWAYS.len() + guard::of_contact(self.contact).len()
    }

    fn spec(&self, i: usize) -> EventSpec {
        EventSpec { direction: Direction::Falling, terminal: self.guard(i).terminal(self.apex_terminal) }
    }

    fn eval(&self, t: f64, y: &[f64; DIM], out: &mut [f64]) {
        let e = self.model.eval_guards(t, y, self.contact, &self.regime, &self.drive, self.ground);
        for (o, g) in out.iter_mut().zip(self.guards()) {
            *o = (g.value)(self, &e, y);
        }
    }
}
