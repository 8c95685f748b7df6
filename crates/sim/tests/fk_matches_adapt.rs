//! The simulator's tool frame against perimo-adapt's kinematics read from
//! the same URDF (the controller's model), for random configurations within
//! the joint limits.
//!
//! Two comparisons:
//! - the pose the sim *reports* (`RobotState::tool_position`, its f64
//!   [`perimo_sim::ArmKinematics`] of the measured joints `RobotState::q`)
//!   against `perimo_adapt::Chain` of the same `q`: both f64, 1e-9 m;
//! - the pose of rapier's simulated bodies (f32) against the chain: f32
//!   rounding over ~12 composed poses gives a few 1e-7 m; tolerance 1e-6 m
//!   (the bound).

use nalgebra::Vector3;
use perimo_adapt::Chain;
use perimo_sim::{RobotModel, SimConfig, Surface, World};
use rand::{Rng, SeedableRng, rngs::StdRng};

#[test]
fn sim_tool_tip_matches_adapt_chain() {
    let mut rng = StdRng::seed_from_u64(2016);
    for robot in RobotModel::ALL {
        let chain = Chain::from_urdf_file(robot.urdf_path(), "base_link", "tool_tip")
            .expect("perimo-adapt reads the URDF");
        let mut ws = chain.workspace();
        let mut config = SimConfig::for_robot(robot);
        config.surface = Surface::None;
        let mut world = World::new(config).expect("world");
        let mut worst_model: f64 = 0.0;
        let mut worst_rapier: f64 = 0.0;
        let mut worst_rot: f64 = 0.0;
        for _ in 0..300 {
            let mut q = [0.0; 7];
            for (qi, lim) in q.iter_mut().zip(world.kinematics().limits()) {
                *qi = rng.random_range(lim[0]..lim[1]);
            }
            world.set_configuration(&q).expect("within limits");
            // rapier stores joint coordinates in f32: the measured q differs
            // from the commanded one by ~1e-7 rad. The reported pose is the
            // model of the *measured* joints; rapier's bodies sit at q.
            let s = world.state();
            let of_measured = chain.forward_kinematics(&s.q, &mut ws).expect("fk");
            let reference = chain.forward_kinematics(&q, &mut ws).expect("fk");
            let reported = Vector3::from(s.tool_position);
            worst_model = worst_model.max((reported - of_measured.translation.vector).norm());
            let [x, y, z, w] = s.tool_orientation;
            let rq =
                nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
            worst_rot = worst_rot.max(rq.angle_to(&of_measured.rotation));
            let simulated = world.simulated_tool_tip_pose();
            worst_rapier = worst_rapier
                .max((simulated.translation.vector - reference.translation.vector).norm());
        }
        println!(
            "{robot:?}: reported vs adapt {worst_model:.1e} m ({worst_rot:.1e} rad), rapier vs adapt {worst_rapier:.1e} m"
        );
        assert!(worst_model < 1e-9, "{robot:?}: {worst_model}");
        assert!(worst_rot < 1e-9, "{robot:?}: {worst_rot}");
        assert!(worst_rapier < 1e-6, "{robot:?}: {worst_rapier}");
    }
}
