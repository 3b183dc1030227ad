//! The guards that end a stretch of smooth dynamics: each pairs a function of the state with
//! what happens when it fires, as Drake's witness functions pair a function with its handler.
//!
//! Every guard is positive while the stretch holds and fires when it falls through zero (the
//! one direction the simulator watches). All are terminal except the apex, which ends a
//! stretch only when the run stops at the first apex ([`apexes`]).
//!
//! # Adding a force law with a kink
//! A force that switches branch (a stop engaging, a cable going slack) is held on one branch
//! through a stretch and switched only at a located event, so that no step straddles the kink:
//! 1. `dynamics.rs`: a flag in `Regime`; the force applied only while the flag holds in
//!    `Model::eval_impl`; its switching function in `Eval` (positive on the flag's branch); and
//!    the flag set from that function's strict sign in `regime_of`.
//! 2. `params.rs`: its parameters, documented and validated.
//! 3. Here: one [`Guard`] in [`ALWAYS`] (or in the contact lists, for a force that acts only on
//!    the ground), whose value is the switching function held to the current branch
//!    (`held(regime.flag, e.sw_…)`) and whose reaction is [`Reaction::Switch`] with the
//!    function that flips the flag.
//!
//! Nothing else changes: the segment evaluates every guard in its list, the episode applies
//! every reaction, and the new guard is recorded like the others.

use super::segment::Segment;
use super::Failure;
use crate::dynamics::{Contact, Eval, Regime, DIM};

/// A finite stand-in for a guard that cannot fire (an edge at infinity, a branch that does not
/// exist), so that root finding never meets ∞ − ∞.
pub(crate) const FAR: f64 = 1.0;

/// What the episode does when a guard fires (`Episode`'s handlers, one per reaction).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Reaction {
    /// The episode ends with this failure.
    Fail(Failure),
    /// The foot crosses onto the next level ahead (`+1`) or behind (`-1`).
    Edge(isize),
    /// A force law changes branch: the function sets its flag in the regime after the crossing
    /// (the state there cannot tell which side it is on) from the regime before and the
    /// dynamics at the crossing.
    Switch(fn(before: &Regime, e: &Eval, after: &mut Regime)),
    /// The foot touches the ground and starts to slide.
    Touchdown,
    /// The foot leaves the ground.
    Liftoff,
    /// The body's highest point in a flight.
    Apex,
    /// A sliding foot stops: it sticks if static friction can hold it, else slides back.
    FootStops,
    /// A sticking foot's friction reaches its static limit: it slips.
    Slip,
}

/// One guard: its function (positive while the stretch holds) and its reaction.
#[derive(Clone, Copy)]
pub(crate) struct Guard {
    /// The guard at time and state `y`, given the dynamics `e` evaluated there.
    pub value: fn(seg: &Segment<'_>, e: &Eval, y: &[f64; DIM]) -> f64,
    /// What happens when it falls through zero.
    pub reaction: Reaction,
}

/// Signed so that it is positive while the flag holds.
pub(crate) fn held(flag: bool, value: f64) -> f64 {
    if flag {
        value
    } else {
        -value
    }
}

/// The foot's height above the ground under it, m.
fn clearance(seg: &Segment<'_>, e: &Eval) -> f64 {
    e.foot[1] - seg.ground
}

/// The guards of every contact state, in the order the solver sees them (where two fire at
/// the same instant, the earlier one wins).
pub(crate) const ALWAYS: [Guard; 10] = [
    // The knee point goes below the ground under it.
    Guard {
        value: |seg, e, _| e.knee[1] - seg.terrain.height(e.knee[0]),
        reaction: Reaction::Fail(Failure::KneeTouch),
    },
    // The hip or an end of the body bar goes below the ground under it.
    Guard {
        value: |seg, _, y| y[1] - seg.terrain.max_height(y[0] + seg.model.body_back, y[0] + seg.model.body_front),
        reaction: Reaction::Fail(Failure::BodyTouch),
    },
    Guard { value: |seg, _, y| y[3] - seg.model.fail_min, reaction: Reaction::Fail(Failure::KneeFlexLimit) },
    Guard { value: |seg, _, y| seg.model.fail_max - y[3], reaction: Reaction::Fail(Failure::KneeExtLimit) },
    Guard {
        value: |seg, e, _| {
            let hi = seg.terrain.bounds(seg.level).1;
            if hi.is_finite() {
                hi - e.foot[0]
            } else {
                FAR
            }
        },
        reaction: Reaction::Edge(1),
    },
    Guard {
        value: |seg, e, _| {
            let lo = seg.terrain.bounds(seg.level).0;
            if lo.is_finite() {
                e.foot[0] - lo
            } else {
                FAR
            }
        },
        reaction: Reaction::Edge(-1),
    },
    // The flexion stop engages or releases.
    Guard {
        value: |seg, e, _| held(seg.regime.flex_stop, e.sw_flex),
        reaction: Reaction::Switch(|before, _, after| after.flex_stop = !before.flex_stop),
    },
    // The extension stop engages or releases.
    Guard {
        value: |seg, e, _| held(seg.regime.ext_stop, e.sw_ext),
        reaction: Reaction::Switch(|before, _, after| after.ext_stop = !before.ext_stop),
    },
    // A tension-only spring goes slack or taut.
    Guard {
        value: |seg, e, _| if seg.model.tension_only { held(seg.regime.taut, e.sw_spring) } else { FAR },
        reaction: Reaction::Switch(|before, _, after| after.taut = !before.taut),
    },
    // The servo torque reaches its limit or leaves it.
    Guard {
        value: |seg, e, _| {
            let limit = seg.model.torque_limit;
            if !limit.is_finite() {
                return FAR;
            }
            match seg.regime.hip_saturated {
                0 => limit - e.hip_torque_raw.abs(),
                1 => e.hip_torque_raw - limit,
                _ => -limit - e.hip_torque_raw,
            }
        },
        reaction: Reaction::Switch(|before, e, after| {
            after.hip_saturated = match before.hip_saturated {
                0 if e.hip_torque_raw > 0.0 => 1,
                0 => -1,
                _ => 0,
            }
        }),
    },
];

/// The foot leaves the ground.
const LIFTOFF: Guard = Guard { value: |seg, e, _| -clearance(seg, e), reaction: Reaction::Liftoff };

/// The ground's damping factor `1 − b·ẏ_foot` reaches zero (the normal force with it).
const GROUND_DAMPING: Guard = Guard {
    value: |seg, e, _| held(seg.regime.ground_damped, e.sw_ground),
    reaction: Reaction::Switch(|before, _, after| after.ground_damped = !before.ground_damped),
};

/// In flight, after [`ALWAYS`].
pub(crate) const FLIGHT: [Guard; 2] = [
    Guard { value: |seg, e, _| clearance(seg, e), reaction: Reaction::Touchdown },
    // Body ẏ falls through zero.
    Guard { value: |_, _, y| y[5], reaction: Reaction::Apex },
];

/// In a slide, after [`ALWAYS`].
pub(crate) const SLIDE: [Guard; 3] = [
    LIFTOFF,
    GROUND_DAMPING,
    // The foot's velocity along the slide reaches zero.
    Guard {
        value: |seg, e, _| match seg.contact {
            Contact::Slide(dir) => dir.sign() * e.foot_vel[0],
            _ => FAR,
        },
        reaction: Reaction::FootStops,
    },
];

/// In stick, after [`ALWAYS`].
pub(crate) const STICK: [Guard; 3] = [
    LIFTOFF,
    GROUND_DAMPING,
    // The friction margin μ_stick·Gy − |λ| reaches zero.
    Guard { value: |seg, e, _| seg.model.mu_stick * e.gy - e.gx.abs(), reaction: Reaction::Slip },
];

/// The guards after [`ALWAYS`] that only contact state `contact` has.
pub(crate) fn of_contact(contact: Contact) -> &'static [Guard] {
    match contact {
        Contact::Flight => &FLIGHT,
        Contact::Slide(_) => &SLIDE,
        Contact::Stick => &STICK,
    }
}

/// Bit `i` set where guard `i` of contact state `contact` is an apex: the guard that lets the
/// integration pass unless the run stops at the first apex. (A mask from the tables, since the
/// solver asks this of every guard at every step.)
pub(crate) fn apexes(contact: Contact) -> u32 {
    const fn mask(own: &[Guard]) -> u32 {
        let mut bits = 0;
        let mut i = 0;
        while i < ALWAYS.len() + own.len() {
            let g = if i < ALWAYS.len() { &ALWAYS[i] } else { &own[i - ALWAYS.len()] };
            if matches!(g.reaction, Reaction::Apex) {
                bits |= 1 << i;
            }
            i += 1;
        }
        bits
    }
    const IN_FLIGHT: u32 = mask(&FLIGHT);
    const IN_SLIDE: u32 = mask(&SLIDE);
    const IN_STICK: u32 = mask(&STICK);
    match contact {
        Contact::Flight => IN_FLIGHT,
        Contact::Slide(_) => IN_SLIDE,
        Contact::Stick => IN_STICK,
    }
}
