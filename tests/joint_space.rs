//! The joint-space DMP mode (`controller.space = "joint"`, §4.3) on the
//! simulated CB-i arm, as the paper's Fig. 10: the demonstration's tool
//! positions are learned as 7 joint trajectories (through IK), the arm
//! replays them in free space, and gesture coaching in task space reaches the
//! joints through `C_q = J† C_y`, eq. (37): the pulled part of the period
//! moves towards the hand and the rest stays; the joint trajectories change;
//! pointing moves the centre, the open hand slows the motion down.

use perimo_adapt::{Chain, GestureFrame, GestureKind, Method};
use perimo_controller::{
    Controller, ControllerConfig, Feedback, Inputs, MotionSpace, Output, Phase,
};
use perimo_runtime::SurfaceSpec;
use perimo_runtime::bridge::{sim_config, sim_config_for};
use perimo_sim::{Command, Demonstrator, ImpedanceCommand, RobotModel, WipingPattern, World};
use std::f64::consts::TAU;

const RATE: f64 = 500.0;
const BINS: usize = 40;

struct Rig {
    world: World,
    chain: Chain,
    c: Controller,
    out: Output,
}

fn feedback(world: &World) -> Feedback {
    perimo_runtime::bridge::feedback_from_sim(world.time(), world.state())
}

fn command(out: &Output) -> Command {
    Command::CartesianImpedance(ImpedanceCommand {
        position: out.command.position,
        orientation: out.command.orientation,
        stiffness: out.command.stiffness,
        damping_ratio: out.command.damping_ratio,
        feedforward_wrench: [0.0; 6],
    })
}

fn joint_config() -> ControllerConfig {
    let mut cfg = ControllerConfig::new(Method::ChangeReference, RATE);
    cfg.space = MotionSpace::Joint;
    cfg
}

impl Rig {
    /// `robot` (torque controlled, Cartesian impedance to the FK of the
    /// joint DMP), the table 10 cm below the demonstrated wipe.
    fn learned(robot: &perimo_sim::Robot) -> Self {
        let mut sc = sim_config_for(robot, SurfaceSpec::Flat, RATE, 3).unwrap();
        if let perimo_sim::Surface::Flat { height } = &mut sc.surface {
            *height -= 0.1;
        }
        let centre = match robot {
            perimo_sim::Robot::Preset(m) => m.nominal_wiping_center(),
            perimo_sim::Robot::Urdf(_) => sc.wiping_center.unwrap(),
        };
        let mut world = World::new(sc).unwrap();
        let chain = world.arm().tool_chain().unwrap();
        let mut c = Controller::new(joint_config())
            .unwrap()
            .with_kinematics(chain.clone())
            .unwrap();
        let mut demo = Demonstrator::new(
            WipingPattern::LeftRight,
            [centre[0], centre[1], centre[2] + 0.03],
            [0.0, 0.08],
            0.8,
        )
        .unwrap()
        .with_imperfections(0.03, 20.0, 0.001, 120.0, 3)
        .unwrap();
        let mut out = Output::default();
        let mut next = 0.0;
        let mut last: Option<f64> = None;
        while c.phase() == Phase::Demonstrate {
            let fb = feedback(&world);
            let mut demo_in = None;
            if fb.time >= next {
                let gap = last.map_or(1.0 / 120.0, |p| fb.time - p);
                demo_in = Some((demo.sample(fb.time), gap));
                last = Some(fb.time);
                next += 1.0 / 120.0;
            }
            let inputs = Inputs {
                demo: demo_in,
                ..Inputs::default()
            };
            c.step(&fb, &inputs, &mut out);
            world.step(&command(&out)).unwrap();
            assert!(
                fb.time < 60.0,
                "the joint-space demonstration did not converge"
            );
        }
        assert_eq!(c.phase(), Phase::Reproduce);
        assert_eq!(c.dmp().dof(), chain.dof());
        let mut rig = Self {
            world,
            chain,
            c,
            out,
        };
        // Glide in and settle: 4 periods.
        rig.run(4.0, |_, _| None);
        rig
    }

    fn period(&self) -> f64 {
        TAU / self.c.dmp().frequency()
    }

    /// Runs `periods` periods; `coach(frac, x)` gives the gesture. Returns
    /// per step (period fraction, commanded tool position, joint command).
    fn run(
        &mut self,
        periods: f64,
        coach: impl Fn(f64, &[f64; 3]) -> Option<GestureFrame>,
    ) -> Vec<(f64, [f64; 3], [f64; 7])> {
        let n = (periods * self.period() * RATE) as usize;
        let mut rows = Vec::with_capacity(n);
        for _ in 0..n {
            let fb = feedback(&self.world);
            let frac = self.c.dmp().phase() / TAU;
            let g = coach(frac, &fb.tool_position);
            let inputs = Inputs {
                gesture: g.as_ref(),
                ..Inputs::default()
            };
            self.c.step(&fb, &inputs, &mut self.out);
            assert_ne!(self.c.phase(), Phase::Hold, "{:?}", self.c.hold_reason());
            let q = self
                .out
                .joint_position
                .expect("joint space commands joints");
            rows.push((frac, self.out.command.position, q));
            self.world.step(&command(&self.out)).unwrap();
        }
        rows
    }

    /// The left hand of a coach standing at +x, held as a person pulling
    /// the part of the wipe from `frac` of the period on would: the field
    /// centre (36) 2 cm behind where the tool is at `frac` (along its motion
    /// there, in the table's plane), so that the tool then moves straight
    /// away from it (ϕ ≈ π, where the field (29) is strongest), the forearm
    /// pointing down at the robot. Returns (wrist, elbow).
    fn hand_behind(rows: &[(f64, [f64; 3], [f64; 7])], frac: f64) -> ([f64; 3], [f64; 3]) {
        let b = binned(rows, |r| r.1);
        let i = ((frac * BINS as f64) as usize).min(BINS - 2);
        let (p, q) = (b[i], b[i + 1]);
        let v = [q[0] - p[0], q[1] - p[1]];
        let len = v[0].hypot(v[1]);
        let o = [p[0] - 0.02 * v[0] / len, p[1] - 0.02 * v[1] / len, p[2]];
        // d_L = −(x_w − x_e)/‖·‖ towards the coach; x_w = o + ξ_L d_L.
        let n = 0.25f64.hypot(0.1);
        let d = [0.25 / n, 0.0, 0.1 / n];
        let wrist = [o[0] + 0.1 * d[0], o[1], o[2] + 0.1 * d[2]];
        (wrist, [wrist[0] + 0.25, wrist[1], wrist[2] + 0.1])
    }

    fn frame(
        &self,
        kind: GestureKind,
        target: [f64; 3],
        hand: ([f64; 3], [f64; 3]),
    ) -> GestureFrame {
        let (wrist, elbow) = hand;
        GestureFrame {
            left_wrist: wrist,
            left_elbow: elbow,
            right_wrist: [wrist[0], wrist[1] + 2.0, wrist[2]],
            right_elbow: [elbow[0], elbow[1] + 2.0, elbow[2]],
            kind,
            target,
            hand: None,
        }
    }
}

/// Mean of the rows' values per part of the period.
fn binned<const N: usize>(
    rows: &[(f64, [f64; 3], [f64; 7])],
    pick: impl Fn(&(f64, [f64; 3], [f64; 7])) -> [f64; N],
) -> Vec<[f64; N]> {
    let mut sum = [[0.0; N]; BINS];
    let mut n = [0usize; BINS];
    for r in rows {
        let b = ((r.0 * BINS as f64) as usize).min(BINS - 1);
        let v = pick(r);
        for k in 0..N {
            sum[b][k] += v[k];
        }
        n[b] += 1;
    }
    sum.iter()
        .zip(&n)
        .map(|(s, &c)| {
            assert!(c > 0, "a part of the period was not seen");
            let mut m = [0.0; N];
            for k in 0..N {
                m[k] = s[k] / c as f64;
            }
            m
        })
        .collect()
}

fn dist_xy(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

#[test]
fn gesture_coaching_in_joint_space_on_the_cbi_arm() {
    let mut rig = Rig::learned(&RobotModel::Cbi.into());
    check_joint_space_coaching(&mut rig, "CB-i");
    // The skill is a 7-DOF joint-space skill that a joint-space controller
    // loads and a task-space one refuses.
    let skill = rig.c.skill();
    assert_eq!(skill.dmp.dof, 7);
    assert!(Controller::from_skill(joint_config(), &skill).is_ok());
    let err = Controller::from_skill(ControllerConfig::new(Method::ChangeReference, RATE), &skill)
        .unwrap_err()
        .to_string();
    assert!(err.contains("7"), "{err}");
}

/// The same on the 6-joint UR5 from its published URDF: a 6-DOF joint DMP,
/// and its skill refused by a 7-joint arm.
#[test]
fn gesture_coaching_in_joint_space_on_a_six_joint_published_arm() {
    let ur5 = perimo_test_support::arms::PUBLISHED_ARMS
        .iter()
        .find(|a| a.name == "ur5")
        .unwrap();
    let robot = perimo_sim::ArmSpec::new(ur5.urdf_path(), ur5.base_link, ur5.flange_link).into();
    let mut rig = Rig::learned(&robot);
    assert_eq!(rig.c.dmp().dof(), 6);
    check_joint_space_coaching(&mut rig, "UR5");
    // Back to the pattern before coaching (Fig. 10), every joint.
    assert!(rig.c.restore_original());
    let original = rig.c.original().unwrap();
    assert_eq!(original.goal().len(), 6);
    assert_eq!(rig.c.dmp().weights(), original.weights());
    let skill = rig.c.skill();
    assert_eq!(skill.dmp.dof, 6);
    let cbi = Chain::from_urdf_file(
        sim_config(RobotModel::Cbi, SurfaceSpec::Flat, RATE, 1).urdf(),
        "base_link",
        "tool_tip",
    )
    .unwrap();
    let e = Controller::from_skill(joint_config(), &skill)
        .unwrap()
        .with_kinematics(cbi)
        .unwrap_err();
    assert!(e.to_string().contains("6 joints, the arm 7"), "{e}");
}

/// Gesture coaching in joint space: a pull moves its part of the period
/// towards the hand (and the joint trajectories with it), pointing moves
/// the centre, the open hand slows the motion while shown.
fn check_joint_space_coaching(rig: &mut Rig, arm: &str) {
    let before = rig.run(1.0, |_, _| None);
    let omega = rig.c.dmp().frequency();

    // Pull with two fingers in 10-40 % of the period, for 4 periods, the
    // hand beside the stroke where that part begins.
    let hand = Rig::hand_behind(&before, 0.1);
    let pull = rig.frame(GestureKind::TwoFingerPull, [0.0; 3], hand);
    rig.run(4.0, |frac, _| (0.1..0.4).contains(&frac).then_some(pull));
    rig.run(1.0, |_, _| None); // released after coach_release_s
    assert_eq!(rig.c.phase(), Phase::Reproduce);
    let after = rig.run(1.0, |_, _| None);

    let (wrist, _) = hand;
    let b = binned(&before, |r| r.1);
    let a = binned(&after, |r| r.1);
    let closer: Vec<f64> = b
        .iter()
        .zip(&a)
        .map(|(b, a)| dist_xy(b, &wrist) - dist_xy(a, &wrist))
        .collect();
    let frac = |i: usize| (i as f64 + 0.5) / BINS as f64;
    let inside: Vec<f64> = (0..BINS)
        .filter(|&i| (0.1..0.4).contains(&frac(i)))
        .map(|i| closer[i])
        .collect();
    let opposite: Vec<f64> = (0..BINS)
        .filter(|&i| frac(i) >= 0.7)
        .map(|i| closer[i])
        .collect();
    let mean_inside = inside.iter().sum::<f64>() / inside.len() as f64;
    let max_opposite = opposite.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mm: Vec<String> = closer.iter().map(|v| format!("{:.1}", v * 1e3)).collect();
    assert!(
        mean_inside > 0.004,
        "{arm}: coached part moved {mean_inside} m towards the hand: {mm:?}"
    );
    assert!(
        max_opposite < 0.002,
        "{arm}: the opposite part moved {max_opposite} m: {mm:?}"
    );
    // The joint trajectories carry the change (eq. (37)).
    let qb = binned(&before, |r| r.2);
    let qa = binned(&after, |r| r.2);
    let dq = qb
        .iter()
        .zip(&qa)
        .flat_map(|(b, a)| b.iter().zip(a).map(|(x, y)| (x - y).abs()))
        .fold(0.0f64, f64::max);
    assert!(dq > 0.005, "largest joint change {dq} rad");

    // Point with one finger to a centre 5 cm along +y: the joint goal
    // becomes the IK of the target (its tool position is the target in x,
    // y), and the path moves with its goal. (The path's mean is not its
    // goal's tool position, the kinematics being nonlinear, so the path
    // moves by the goal's shift, not by exactly 5 cm.)
    let goal_tip = |rig: &Rig| {
        let mut ws = rig.chain.workspace();
        let t = rig
            .chain
            .forward_kinematics(rig.c.dmp().goal(), &mut ws)
            .unwrap();
        [t.translation.x, t.translation.y, t.translation.z]
    };
    let c0: [f64; 3] = mean(&after);
    let g0 = goal_tip(rig);
    let target = [c0[0], c0[1] + 0.05, c0[2]];
    let point = rig.frame(GestureKind::OneFingerPoint, target, hand);
    rig.run(3.0, |_, _| Some(point));
    rig.run(1.0, |_, _| None);
    let moved = rig.run(1.0, |_, _| None);
    let c1 = mean(&moved);
    let g1 = goal_tip(rig);
    assert!(
        dist_xy(&g1, &target) < 0.005,
        "{arm}: goal at {g1:?}, target {target:?}"
    );
    for k in 0..2 {
        let (path, goal) = (c1[k] - c0[k], g1[k] - g0[k]);
        assert!(
            (path - goal).abs() < 0.01,
            "{arm}: axis {k}: the path moved {path} m, its goal {goal} m"
        );
    }
    assert!(c1[1] - c0[1] > 0.03, "centre {c0:?} -> {c1:?}");

    // The open hand halves the frequency while shown; it comes back.
    let open = rig.frame(GestureKind::OpenHand, [0.0; 3], hand);
    rig.run(2.0, |_, _| Some(open));
    let slow = rig.c.dmp().frequency() / omega;
    assert!((0.45..0.6).contains(&slow), "frequency ratio {slow}");
    rig.run(2.0, |_, _| None);
    let back = rig.c.dmp().frequency() / omega;
    eprintln!(
        "joint space, {arm}: pull {:.1} mm towards the hand inside, {:.2} mm at most opposite; \
         largest joint change {dq:.4} rad; centre moved {:.1} mm along y; open hand {slow:.2}, after {back:.3}",
        mean_inside * 1e3,
        max_opposite * 1e3,
        (c1[1] - c0[1]) * 1e3
    );
    assert!((back - 1.0).abs() < 0.03, "frequency ratio after {back}");
    let _ = rig.chain.dof();
}

fn mean(rows: &[(f64, [f64; 3], [f64; 7])]) -> [f64; 3] {
    let mut m = [0.0; 3];
    for r in rows {
        for (mk, v) in m.iter_mut().zip(r.1) {
            *mk += v / rows.len() as f64;
        }
    }
    m
}

#[test]
fn joint_space_without_kinematics_holds_and_says_why() {
    let mut c = Controller::new(joint_config()).unwrap();
    let mut out = Output::default();
    let fb = Feedback {
        time: 0.002,
        tool_position: [0.5, 0.0, 0.2],
        tool_orientation: [1.0, 0.0, 0.0, 0.0],
        ..Feedback::default()
    };
    c.step(&fb, &Inputs::default(), &mut out);
    assert_eq!(c.phase(), Phase::Hold);
    assert!(c.hold_reason().unwrap().contains("kinematics"));
    // A chain of fewer than 6 joints is refused.
    let two = r#"<robot name="r"><link name="b"/><link name="l"/><link name="t"/>
      <joint name="j1" type="revolute"><parent link="b"/><child link="l"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="j2" type="revolute"><parent link="l"/><child link="t"/><origin xyz="0.3 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
    </robot>"#;
    let chain = Chain::from_urdf_str(two, "b", "t").unwrap();
    let e = Controller::new(joint_config())
        .unwrap()
        .with_kinematics(chain)
        .unwrap_err();
    assert!(e.to_string().contains("6 or 7 joints"), "{e}");
}

/// Tracked hands without a recognised gesture do not coach, in joint space
/// too: the same hand as the pull above, held all period with no gesture,
/// changes the motion by less than 1 mm.
#[test]
fn tracked_hands_without_a_gesture_do_not_coach_in_joint_space() {
    let mut rig = Rig::learned(&RobotModel::Cbi.into());
    let before = rig.run(1.0, |_, _| None);
    let hand = Rig::hand_behind(&before, 0.1);
    let none = rig.frame(GestureKind::None, [0.0; 3], hand);
    rig.run(4.0, |_, _| Some(none));
    assert_eq!(rig.c.phase(), Phase::Reproduce, "a tracked hand coached");
    let after = rig.run(1.0, |_, _| None);
    let b = binned(&before, |r| r.1);
    let a = binned(&after, |r| r.1);
    let moved = b
        .iter()
        .zip(&a)
        .map(|(b, a)| dist_xy(b, a))
        .fold(0.0f64, f64::max);
    eprintln!(
        "joint space, CB-i: hands without a gesture moved the motion {:.3} mm",
        moved * 1e3
    );
    assert!(
        moved < 0.001,
        "hands without a gesture moved the motion {moved} m"
    );
}
