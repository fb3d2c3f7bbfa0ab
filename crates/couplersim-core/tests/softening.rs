//! Members whose law falls in a massless series: a tube on a falling piece of its plateau, a
//! car body past the peak of its collapse curve. The chain is solved for the falling member's
//! deflection (its inverse law has no single branch there); the results must not depend on the
//! steps, must be the limit of a small joint mass between the members, and a chain that snaps
//! must book what it releases.
mod common;
use common::*;
use couplersim_core::*;

/// A tube whose plateau falls from 270 to 170 kN over its 0.3 m stroke, triggering at the
/// plateau's start (no trigger drop: a joint mass would keep ringing from one, undamped).
fn falling_tube() -> NodeSpec {
    el("tube", ElementKind::DeformationTube { k: 2e9, trigger_force: 2.7e5, plateau_stroke: vec![0.0, 0.3], plateau_force: vec![2.7e5, 1.7e5] })
}

/// A car body that collapses at 2 MN after 10 mm and falls to 1.2 MN over the next 40 mm.
fn peaked_body() -> NodeSpec {
    el("body", ElementKind::CarBody { crush: vec![0.0, 0.01, 0.05, 0.4], force: vec![0.0, 2e6, 1.2e6, 1.2e6] })
}

fn spring(k: f64) -> NodeSpec {
    el("spring", ElementKind::LinearSpring { k })
}

/// Car `m` into the wall through `front` then `back`, with a joint of mass `mj` between them
/// instead of the massless series.
fn with_joint(m: f64, v0: f64, mj: f64, front: NodeSpec, back: NodeSpec) -> ModelSpec {
    ModelSpec {
        name: "joint".into(),
        gravity: 9.81,
        cars: vec![car("m", m, v0), car("joint", mj, v0)],
        friction: Default::default(),
        interfaces: vec![iface("front", "m", "joint", front), iface("back", "joint", WALL, back)],
    }
}

/// Final kinetic energy and the falling member's work (the first element of the series, the
/// second of the joint model), J.
fn figures(r: &SimResult, member: usize) -> (f64, f64) {
    let s = r.summary();
    (s.final_kinetic_j, s.elements[member].work_j)
}

/// A falling tube in parallel with a soft spring: the group's law falls (−233 kN/m).
fn falling_group() -> NodeSpec {
    NodeSpec::Parallel(vec![falling_tube(), el("guide", ElementKind::LinearSpring { k: 1e5 })])
}

/// Two falling tubes in parallel with a soft spring: the second (400 to 200 kN over 0.2 m)
/// triggers after the first and reaches its end stop.
fn two_falling_tubes() -> NodeSpec {
    let second = el("second", ElementKind::DeformationTube { k: 2e9, trigger_force: 4e5, plateau_stroke: vec![0.0, 0.2], plateau_force: vec![4e5, 2e5] });
    NodeSpec::Parallel(vec![falling_tube(), second, el("guide", ElementKind::LinearSpring { k: 1e5 })])
}

/// A falling tube in parallel with a rubber buffer (which goes solid).
fn falling_tube_beside_a_rubber() -> NodeSpec {
    NodeSpec::Parallel(vec![falling_tube(), rubber("rubber")])
}

/// A car body past its collapse peak in parallel with a soft spring.
fn peaked_body_group() -> NodeSpec {
    NodeSpec::Parallel(vec![peaked_body(), el("guide", ElementKind::LinearSpring { k: 1e5 })])
}

/// The same with a stiff spring in series with the tube, inside the group.
fn falling_group_of_series() -> NodeSpec {
    NodeSpec::Parallel(vec![NodeSpec::Series(vec![falling_tube(), el("stiff", ElementKind::LinearSpring { k: 1e9 })]), el("guide", ElementKind::LinearSpring { k: 1e5 })])
}

/// The massless series against RK4 at a small step and against the joint-mass model at a
/// small joint mass; every sample of the series carries one force through the falling member
/// (the sum of the forces of its elements `through`) and the spring (the last element).
fn check_against_limits(falling: fn() -> NodeSpec, through: &[usize], m: f64, v0: f64, limit: JointLimit, joint_tol: f64) {
    let massless = into_wall(m, v0, NodeSpec::Series(vec![falling(), spring(1e8)]));
    let e0 = 0.5 * m * v0 * v0;
    let reference = run(&massless, &rk4(1e-5, 1.0)).unwrap();
    let (ke_ref, w_ref) = figures(&reference, 0);
    for rtol in [1e-3, 1e-6] {
        let r = run(&massless, &dopri(rtol, 1.0)).unwrap();
        let (ke, w) = figures(&r, 0);
        assert!((ke - ke_ref).abs() < 1e-5 * e0 && (w - w_ref).abs() < 1e-5 * e0, "rtol {rtol}: KE {ke} vs {ke_ref}, work {w} vs {w_ref} J");
        assert!(r.summary().max_abs_balance_error < 1e-6, "rtol {rtol}: balance {:e}", r.summary().max_abs_balance_error);
        // one force through the chain: the falling member's own law agrees with the spring's
        let n = r.elem_names.len();
        for i in 0..r.n_samples() {
            let (a, b) = (through.iter().map(|&k| r.elem_force[i * n + k]).sum::<f64>(), r.elem_force[i * n + n - 1]);
            assert!((a - b).abs() <= 1e-6 * a.abs().max(1e3), "rtol {rtol}, t = {}: {a} N vs {b} N", r.time[i]);
        }
    }
    let absorbed: f64 = through.iter().map(|&k| reference.summary().elements[k].work_j).sum();
    assert!(absorbed > 0.5 * e0, "the falling member took {absorbed} J of {e0} J");
    let joint = |mj: f64| figures(&run(&with_joint(m, v0, mj, spring(1e8), falling()), &dopri(1e-9, 1.0)).unwrap(), 1);
    let (ke_j, w_j) = match limit {
        JointLimit::At(mj) => joint(mj),
        JointLimit::Linear(mj) => {
            // the error falls linearly with the joint mass: extrapolated from mj and mj/4
            let ((ke_a, w_a), (ke_b, w_b)) = (joint(mj), joint(mj / 4.0));
            (ke_b - (ke_a - ke_b) / 3.0, w_b - (w_a - w_b) / 3.0)
        }
    };
    assert!((ke_j - ke_ref).abs() < joint_tol * e0 && (w_j - w_ref).abs() < joint_tol * e0, "joint {limit:?}: KE {ke_j} vs {ke_ref}, work {w_j} vs {w_ref} J");
}

/// The joint-mass model's figures compared: at one small mass, or extrapolated to zero mass
/// from mj and mj/4 where the error is linear in it.
#[derive(Debug, Clone, Copy)]
enum JointLimit {
    At(f64),
    Linear(f64),
}

/// Before the chain was solved for the tube's deflection, the series held the tube's
/// committed yield through each step: rtol 1e-3 ended 278 J of kinetic energy short of RK4
/// (23627.6 J against 23905.2 J), the tube's work 336 J high.
#[test]
fn a_tube_on_a_falling_plateau_in_series_is_the_small_joint_mass_limit() {
    check_against_limits(falling_tube, &[0], 80_000.0, 1.5, JointLimit::At(0.625), 2e-5);
}

/// The same tube in a parallel group whose law falls, in series. The group's deflection was
/// solved for at the chain's force, which has two solutions below the group's yield: rtol
/// 1e-3 ended with 22099 J of kinetic energy, RK4 at 10 µs with 20347 J, at 100 µs with
/// 18792 J. The chain is now solved for the group's deflection beyond its yield, and below
/// it only the rising part of the group's law is seen. (The joint's ringing makes its
/// figures converge unevenly: the tube's work 0.6, 7.8, 3.2 and 0.16 J off at 10, 2.5, 0.625
/// and 0.156 kg.)
#[test]
fn a_parallel_group_whose_law_falls_in_series_is_the_small_joint_mass_limit() {
    check_against_limits(falling_group, &[0, 1], 80_000.0, 1.5, JointLimit::At(0.156), 1e-5);
}

/// The same group with a stiff spring behind the tube, inside it. Before, the group was
/// solved at the chain's force: rtol 1e-3, 1e-6 and 1e-9 ended with 4737, 4811 and 4904 J
/// of kinetic energy, RK4 at 100 and 10 µs with 5287 and 5295 J; all now with 1427.04 J, and
/// the joint-mass model at 0.156 kg with 1427.17 J (the tube's work 1.5 J off: the joint's
/// ringing, 20 J at 0.625 kg).
#[test]
fn a_parallel_group_holding_a_falling_series_in_series_is_the_small_joint_mass_limit() {
    check_against_limits(falling_group_of_series, &[0, 2], 80_000.0, 1.5, JointLimit::At(0.156), 2e-5);
}

/// Found in review: in a stage, the group's other members took their ordinary laws, not
/// their frozen ones, and were not marked where those left their range: the second tube's
/// trigger went unseen by the stages, and rtol 1e-3 ended with 12689.06 J of kinetic energy
/// against 12649.46 J (RK4); a rubber beside the tube that went solid left a balance of
/// 6.9e-5 and 18455.95 J against 18452.36 J.
#[test]
fn the_other_members_of_a_falling_group_keep_their_frozen_laws_in_a_stage() {
    check_against_limits(two_falling_tubes, &[0, 1, 2], 80_000.0, 2.0, JointLimit::At(0.156), 1e-5);
    check_against_limits(falling_tube_beside_a_rubber, &[0, 1], 80_000.0, 1.5, JointLimit::At(0.156), 2e-5);
}

/// Found in review: a car body committed on its collapse curve stays on it within a band
/// of 1e-10 m below its deflection, and the group's slope below its yield was taken inside
/// it: the law's continuation beyond the yield fell, and every run stopped at 10 ms
/// (NoConvergence). The joint-mass model converges linearly in the joint mass (10205.44 J
/// at 0.625 kg, 10206.10 J at 0.156 kg).
#[test]
fn a_group_with_a_car_body_past_its_peak_in_series_is_the_small_joint_mass_limit() {
    check_against_limits(peaked_body_group, &[0, 1], 80_000.0, 3.0, JointLimit::Linear(0.625), 1e-6);
}

/// A car body past its collapse peak, in series: rtol 1e-3 ended with 9598.5 J of kinetic
/// energy against 9129.0 J (RK4) before the fix. The joint model converges to the massless
/// series linearly in the joint mass (the kinetic energy 16.6, 4.3, 1.0 J off at 10, 2.5,
/// 0.625 kg); extrapolated, it agrees to 0.01 J.
#[test]
fn a_car_body_past_its_collapse_peak_in_series_is_the_small_joint_mass_limit() {
    check_against_limits(peaked_body, &[0], 80_000.0, 3.0, JointLimit::Linear(2.5), 1e-6);
}

/// A plateau that drops steeply after the trigger, steeper than the spring behind it: the
/// chain snaps (its deflection has a local maximum), and the energy it releases is the
/// tube's. Before, nobody booked it: balance 1.8e-2 at rtol 1e-3, 1.3e-8 at 1e-6 but a
/// kinetic energy 860 J off RK4's. (The snap comes with the trigger, whose booking also
/// covers it.)
#[test]
fn a_chain_that_snaps_on_a_falling_plateau_books_what_it_releases() {
    snaps(vec![0.0, 0.02, 0.1, 0.15], vec![1e6, 0.6e6, 0.9e6, 0.9e6], 1e7);
}

/// The same after a flat stretch, far from the trigger: only the chain's snap books it
/// (without, balance 5.1e-3 at rtol 1e-3; before the chain was solved for the tube's
/// deflection, the kinetic energy was 20 J and the tube's work 167 J off RK4's).
#[test]
fn a_chain_that_snaps_mid_plateau_books_what_it_releases() {
    snaps(vec![0.0, 0.03, 0.035, 0.15, 0.2], vec![8e5, 8e5, 4e5, 9e5, 9e5], 4e7);
}

/// 80 t at 2.2 m/s into 40 t standing, through a tube (triggering at its plateau's start)
/// and a spring in series: balance, kinetic energy and the tube's work against RK4's.
fn snaps(stroke: Vec<f64>, force: Vec<f64>, k_spring: f64) {
    let tube = el("tube", ElementKind::DeformationTube { k: 2e9, trigger_force: force[0], plateau_stroke: stroke, plateau_force: force });
    let spec = ModelSpec {
        name: "snap".into(),
        gravity: 9.81,
        cars: vec![car("a", 80_000.0, 2.2), car("b", 40_000.0, 0.0)],
        friction: Default::default(),
        interfaces: vec![iface("ab", "a", "b", NodeSpec::Series(vec![tube, spring(k_spring)]))],
    };
    let e0 = 0.5 * 80_000.0 * 2.2 * 2.2;
    let reference = run(&spec, &rk4(1e-5, 1.0)).unwrap();
    let (ke_ref, w_ref) = figures(&reference, 0);
    for r in [run(&spec, &dopri(1e-3, 1.0)).unwrap(), run(&spec, &dopri(1e-6, 1.0)).unwrap(), reference.clone()] {
        let (ke, w) = figures(&r, 0);
        assert!(r.summary().max_abs_balance_error < 1e-6, "balance {:e}", r.summary().max_abs_balance_error);
        assert!((ke - ke_ref).abs() < 1e-5 * e0 && (w - w_ref).abs() < 1e-5 * e0, "KE {ke} vs {ke_ref}, work {w} vs {w_ref} J");
    }
    // the tube flowed past the drop, onto the rise behind it
    assert!(reference.summary().elements[0].max_deflection_m > 0.03, "{}", reference.summary().elements[0].max_deflection_m);
}

/// A falling plateau behind a rubber buffer, solved against RK4 at 2 µs: dopri5 at rtol 1e-3
/// and 1e-6 within `tol` of the initial energy (kinetic energy; the tube's work within 1e-5),
/// balance below `tol` too.
fn behind_a_rubber(trigger: f64, stroke: Vec<f64>, force: Vec<f64>, v0: f64, tol: f64) {
    let tube = el("tube", ElementKind::DeformationTube { k: 2e9, trigger_force: trigger, plateau_stroke: stroke, plateau_force: force });
    let spec = into_wall(80_000.0, v0, NodeSpec::Series(vec![tube, rubber("rubber")]));
    let e0 = 0.5 * 80_000.0 * v0 * v0;
    let reference = run(&spec, &rk4(2e-6, 1.0)).unwrap();
    let (ke_ref, w_ref) = figures(&reference, 0);
    for r in [run(&spec, &dopri(1e-3, 1.0)).unwrap(), run(&spec, &dopri(1e-6, 1.0)).unwrap(), reference.clone()] {
        let (ke, w) = figures(&r, 0);
        assert!(r.summary().max_abs_balance_error < tol, "balance {:e}", r.summary().max_abs_balance_error);
        assert!((ke - ke_ref).abs() < tol * e0 && (w - w_ref).abs() < 1e-5 * e0, "KE {ke} vs {ke_ref}, work {w} vs {w_ref} J");
    }
    assert!(reference.summary().elements[0].max_deflection_m > 0.02, "{}", reference.summary().elements[0].max_deflection_m);
}

/// A plateau that drops from 800 to 150 kN over 20 mm: as the force falls the rubber unloads
/// first on its stiff neutral line, then on its soft unloading curve, so the chain's
/// deflection peaks inside that piece of the tube's law, not at a knot. Found in review: the
/// solve took a later root there and booked no snap (balance 2.8e-2 with dopri5 at rtol 1e-3
/// and 1e-6, and with RK4).
#[test]
fn a_chain_behind_a_rubber_snaps_where_its_deflection_peaks_between_knots() {
    behind_a_rubber(8e5, vec![0.0, 0.02, 0.1, 0.3], vec![8e5, 1.5e5, 1.5e5, 9e5], 2.0, 1e-6);
}

/// A step across the tube's yield: the rubber is committed below it, and as the chain's force
/// falls again it must unload from the yield (on its neutral line), not slide back down its
/// loading curve. Found in review: that way the chain seemed to snap at once, and dopri5 ended
/// 154 J of kinetic energy off RK4's at rtol 1e-6, the tube's work 167 J (6.7e-4 of the
/// initial energy); now the work agrees to 0.002 J. (At 2.5 m/s the rubber goes solid: with a
/// flat plateau too, the balance is then 7e-5 at rtol 1e-3, 9e-6 at 1e-6.)
#[test]
fn a_rubber_in_series_unloads_from_the_yield_of_a_falling_plateau() {
    behind_a_rubber(6e5, vec![0.0, 0.02, 0.3], vec![6e5, 2e5, 2e5], 2.5, 1e-4);
}

/// A plateau that falls so steeply over its last 20 mm that the chain snaps straight onto the
/// tube's end stop. The step taken again up to the snap ends just past it, and its stages saw
/// the force after the snap: dopri5 at rtol 1e-3 ended with the tube's work 138 J short
/// (36898 J against 37036 J, 7e-4 of the initial energy; found in review). In a stage the
/// chain now goes on along its branch where it would snap.
#[test]
fn a_snap_onto_the_end_stop_is_not_seen_by_the_stages_before_it() {
    for v0 in [2.2, 2.8] {
        let tube = el("tube", ElementKind::DeformationTube { k: 2e9, trigger_force: 8e5, plateau_stroke: vec![0.0, 0.03, 0.05], plateau_force: vec![8e5, 7.5e5, 2e5] });
        let spec = into_wall(80_000.0, v0, NodeSpec::Series(vec![tube, spring(1e7)]));
        let e0 = 0.5 * 80_000.0 * v0 * v0;
        let (ke_ref, w_ref) = figures(&run(&spec, &rk4(2e-6, 1.0)).unwrap(), 0);
        for rtol in [1e-3, 1e-6] {
            let r = run(&spec, &dopri(rtol, 1.0)).unwrap();
            let (ke, w) = figures(&r, 0);
            assert!(r.summary().elements[0].limit_exceeded, "v0 {v0}: the tube reached its end stop");
            assert!(r.summary().max_abs_balance_error < 1e-6, "v0 {v0}, rtol {rtol}: balance {:e}", r.summary().max_abs_balance_error);
            assert!((ke - ke_ref).abs() < 1e-5 * e0 && (w - w_ref).abs() < 1e-5 * e0, "v0 {v0}, rtol {rtol}: KE {ke} vs {ke_ref}, work {w} vs {w_ref} J");
        }
    }
}

/// The output samples inside the step that ends just past a snap lie before it: their
/// interpolant ends on the derivative of the laws before the snap. With the one after it
/// (the chain's force dropped), the largest balance error over the samples, every 1 ms, was
/// 3.65e-4 at rtol 1e-3; with the one before it 5.6e-6 on the cubic Hermite interpolant, and
/// now, on the continuous extension of the step the switch was located in, 5.2e-7: that of
/// the committed states.
#[test]
fn samples_inside_the_step_that_ends_past_a_snap_keep_the_balance() {
    let tube = el("tube", ElementKind::DeformationTube { k: 2e9, trigger_force: 8e5, plateau_stroke: vec![0.0, 0.02, 0.1, 0.3], plateau_force: vec![8e5, 1.5e5, 1.5e5, 9e5] });
    let spec = into_wall(80_000.0, 2.0, NodeSpec::Series(vec![tube, rubber("rubber")]));
    let mut o = dopri(1e-3, 1.0);
    o.output_dt = Some(1e-3);
    let r = run(&spec, &o).unwrap();
    assert!(r.stats.events_located > 0 && r.n_samples() == 1001);
    let worst = r.e_balance_error.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
    assert!(worst < 1e-6, "largest balance error over the samples {worst:e}");
}

/// The output samples inside the steps are taken on the Dormand–Prince continuous extension
/// (fourth order): with a flat plateau behind a rubber at rtol 1e-6, the largest balance error
/// over the samples (every 1 ms) was 4.6e-6 on the cubic Hermite interpolant of the steps'
/// ends (the steps' own 1.7e-7); now 1.8e-7.
#[test]
fn samples_inside_the_steps_keep_the_balance_of_the_steps() {
    let tube = el("tube", ElementKind::DeformationTube { k: 2e9, trigger_force: 8e5, plateau_stroke: vec![0.0, 0.3], plateau_force: vec![8e5, 8e5] });
    let spec = into_wall(80_000.0, 2.0, NodeSpec::Series(vec![tube, rubber("rubber")]));
    let mut o = dopri(1e-6, 1.0);
    o.output_dt = Some(1e-3);
    let r = run(&spec, &o).unwrap();
    let worst = r.e_balance_error.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
    assert!(r.n_samples() == 1001 && worst < 1e-6, "largest balance error over the samples {worst:e}");
}

/// Two tubes whose plateaus fall, in series: the second yields first (280 kN) but rises to
/// 360 kN before it falls, past the first one's yield (300 kN, falling at once). The first
/// falls first along the loading path, and the second unloads from where it flowed to.
/// Found in review: the chain was solved for the member with the lowest yield, the other's
/// inverse law above its yield jumped to its end stop, and every run created energy (final
/// kinetic energy 454.7 kJ from 90 kJ, balance 0.48). Now the members are taken where their
/// laws start to fall. The joint-mass model converges as the root of the joint mass (3.6 and
/// 1.75 J off at 0.625 and 0.156 kg: 31.2 J at zero).
#[test]
fn the_member_whose_law_falls_first_along_the_loading_path_takes_the_fall() {
    let first = || el("first", ElementKind::DeformationTube { k: 2e9, trigger_force: 3e5, plateau_stroke: vec![0.0, 0.3], plateau_force: vec![3e5, 2e5] });
    let second = || el("second", ElementKind::DeformationTube { k: 2e9, trigger_force: 2.8e5, plateau_stroke: vec![0.0, 0.05, 0.3], plateau_force: vec![2.8e5, 3.6e5, 1.5e5] });
    let spec = into_wall(80_000.0, 1.5, NodeSpec::Series(vec![first(), second(), spring(1e8)]));
    let e0 = 0.5 * 80_000.0 * 1.5 * 1.5;
    let works = |r: &SimResult| {
        let s = r.summary();
        (s.final_kinetic_j, s.elements[0].work_j, s.elements[1].work_j)
    };
    let reference = works(&run(&spec, &rk4(1e-5, 1.0)).unwrap());
    for rtol in [1e-3, 1e-6] {
        let r = run(&spec, &dopri(rtol, 1.0)).unwrap();
        let got = works(&r);
        assert!(r.summary().max_abs_balance_error < 1e-6, "rtol {rtol}: balance {:e}", r.summary().max_abs_balance_error);
        assert!((got.0 - reference.0).abs() < 1e-5 * e0 && (got.1 - reference.1).abs() < 1e-5 * e0 && (got.2 - reference.2).abs() < 1e-5 * e0, "rtol {rtol}: {got:?} vs {reference:?}");
    }
    // the first tube took the fall: most of the energy
    assert!(reference.1 > 0.8 * e0 && reference.2 < 0.2 * e0, "{reference:?}");
    let joint = ModelSpec {
        name: "joint".into(),
        gravity: 9.81,
        cars: vec![car("m", 80_000.0, 1.5), car("joint", 0.156, 1.5)],
        friction: Default::default(),
        interfaces: vec![iface("front", "m", "joint", first()), iface("back", "joint", WALL, NodeSpec::Series(vec![second(), spring(1e8)]))],
    };
    let j = works(&run(&joint, &dopri(1e-9, 1.0)).unwrap());
    assert!((j.0 - reference.0).abs() < 3e-5 * e0 && (j.1 - reference.1).abs() < 1e-5 * e0 && (j.2 - reference.2).abs() < 1e-5 * e0, "joint {j:?} vs {reference:?}");
}

/// A car body with two peaks (2 MN at 10 mm, 1.2 MN at 30 mm, 1.6 MN at 50 mm, 1 MN from 80
/// mm) behind a tube that flowed (1 to 2.5 MN over 0.1 m) and a spring: the body falls from
/// its first peak to the knot at 30 mm in one step, at which its curve turns up. In the stages
/// the body follows the piece of its curve it is on, continued straight beyond the knot (the
/// stages of the step that ends there reach past it). Found in review: they followed the curve
/// itself, which turns up at the knot, and dopri5 at rtol 1e-3 and 1e-4 (the same steps)
/// ended with the body's work 7.3 J short of RK4's (254561.31 J against 254568.65 J), the
/// balance 2.0e-5; now within 0.02 J, balance 2.2e-8.
#[test]
fn a_falling_body_in_a_stage_follows_its_piece_of_curve_past_the_next_knot() {
    let body = el("body", ElementKind::CarBody { crush: vec![0.0, 0.01, 0.03, 0.05, 0.08, 0.4], force: vec![0.0, 2e6, 1.2e6, 1.6e6, 1e6, 1e6] });
    let tube = el("tube", ElementKind::DeformationTube { k: 2e9, trigger_force: 1e6, plateau_stroke: vec![0.0, 0.1], plateau_force: vec![1e6, 2.5e6] });
    let spec = into_wall(80_000.0, 3.0, NodeSpec::Series(vec![body, tube, spring(1e8)]));
    let e0 = 0.5 * 80_000.0 * 3.0 * 3.0;
    let reference = run(&spec, &rk4(1e-5, 1.0)).unwrap();
    let (ke_ref, w_ref) = figures(&reference, 0);
    for rtol in [1e-3, 1e-4] {
        let r = run(&spec, &dopri(rtol, 1.0)).unwrap();
        let (ke, w) = figures(&r, 0);
        assert!(r.summary().max_abs_balance_error < 1e-7, "rtol {rtol}: balance {:e}", r.summary().max_abs_balance_error);
        assert!((ke - ke_ref).abs() < 1e-7 * e0 && (w - w_ref).abs() < 1e-7 * e0, "rtol {rtol}: KE {ke} vs {ke_ref}, work {w} vs {w_ref} J");
    }
    // the body went past its second peak
    assert!(reference.summary().elements[0].max_deflection_m > 0.05, "{}", reference.summary().elements[0].max_deflection_m);
}

/// A tube that triggers at 1.9 MN above its plateau, which falls from 1.7 to 1.4 MN, in series
/// with a group of a tube flowing on a rising plateau (0.5 to 0.7 MN) and a spring: when the
/// first tube yields, the group unloads elastically from its state there. Found by a randomised
/// search: its members went on from their states committed below the yield, so dopri5's long
/// steps let the group's tube slide back down its flow law; the first tube's work came out
/// 580 J above RK4's (5.4e-4 of E0), the group 5.6 mm short. Now all runs agree within 3 J.
#[test]
fn a_group_behind_a_falling_member_unloads_from_its_state_at_the_yield() {
    let a = el("a", ElementKind::DeformationTube { k: 2e9, trigger_force: 1.9e6, plateau_stroke: vec![0.0, 0.4], plateau_force: vec![1.7e6, 1.4e6] });
    let b = el("b", ElementKind::DeformationTube { k: 5e8, trigger_force: 5e5, plateau_stroke: vec![0.0, 0.25], plateau_force: vec![5e5, 7e5] });
    let spec = into_wall(60e3, 6.0, NodeSpec::Series(vec![a, NodeSpec::Parallel(vec![b, spring(3e7)])]));
    let works = |o: &Options| {
        let r = run(&spec, o).unwrap();
        let s = r.summary();
        assert!(s.max_abs_balance_error < 2e-6, "{:?} rtol {}: balance {:e}", o.method, o.rtol, s.max_abs_balance_error);
        [s.elements[0].work_j, s.elements[1].work_j, s.elements[2].work_j]
    };
    let fine = works(&rk4(5e-6, 0.3));
    for o in [rk4(1e-5, 0.3), dopri(1e-6, 0.3), dopri(1e-3, 0.3)] {
        let w = works(&o);
        for (k, (x, y)) in w.iter().zip(&fine).enumerate() {
            assert!((x - y).abs() < 5.0, "{:?} rtol {}: member {k}'s work {x} J against RK4's {y} J", o.method, o.rtol);
        }
    }
}
