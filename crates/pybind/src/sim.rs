//! The simulator (perimo-sim): `World`, `Surface`, `RobotState` (the
//! simulated people are in `people`).

use std::path::PathBuf;

use numpy::{PyArray1, PyArray2};
use perimo_sim::{
    ArmSpec, Command, ControlMode, ImpedanceCommand, MAX_DOF as DOF, RobotModel, RobotState,
    SensorParams, SimConfig, SpongeParams, Surface, World,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{
    config_from_kwargs, f, fixed, fl, from_json_value, out1, out2, py_repr, rows_or_broadcast,
    to_py, to_value,
};
use crate::error::{Error, Result, detached, guard};

/// A robot id (`kuka-lwr4`, `armar3`, `cbi`, or an alias: see `RobotModel`'s `FromStr`).
fn robot_from_name(name: &str) -> Result<RobotModel> {
    name.parse()
        .map_err(|e| Error::Param(format!("invalid `robot`: {e}")))
}

/// The robots' URDF files, compiled in: perimo-sim finds `robots/` through
/// the path of its source tree at build time, which is gone when the wheel
/// is installed from a temporary checkout (`pip install git+...`) or copied
/// to another machine. Then the compiled-in text is written once to the
/// temporary directory and used from there.
const EMBEDDED_URDFS: [(RobotModel, &str); 3] = [
    (
        RobotModel::KukaLwr4,
        include_str!("../../../robots/kuka_lwr4.urdf"),
    ),
    (
        RobotModel::Armar3,
        include_str!("../../../robots/armar3_right_arm.urdf"),
    ),
    (
        RobotModel::Cbi,
        include_str!("../../../robots/cbi_right_arm.urdf"),
    ),
];

fn embedded_urdf(model: RobotModel) -> &'static str {
    EMBEDDED_URDFS
        .iter()
        .find(|(m, _)| *m == model)
        .map(|(_, text)| *text)
        .expect("every RobotModel has an embedded URDF")
}

/// A readable URDF file of `model`: the source tree's, or the compiled-in copy.
pub(crate) fn robot_urdf(model: RobotModel) -> Result<PathBuf> {
    let path = model.urdf_path();
    if path.is_file() {
        return Ok(path);
    }
    let dir = std::env::temp_dir().join(format!("perimo-{}-robots", env!("CARGO_PKG_VERSION")));
    let target = dir.join(model.urdf_file_name());
    let text = embedded_urdf(model);
    if std::fs::read_to_string(&target).is_ok_and(|t| t == text) {
        return Ok(target);
    }
    let io = |e: std::io::Error| Error::File {
        path: target.clone(),
        reason: format!("cannot write the compiled-in URDF: {e}"),
    };
    std::fs::create_dir_all(&dir).map_err(io)?;
    let tmp = dir.join(format!(
        ".{}.{}",
        model.urdf_file_name(),
        std::process::id()
    ));
    std::fs::write(&tmp, text).map_err(io)?;
    std::fs::rename(&tmp, &target).map_err(io)?;
    Ok(target)
}

/// Path of a readable URDF file of `robot` ("kuka-lwr4", "armar3", "cbi"),
/// e.g. for `Kinematics`.
#[pyfunction]
pub fn robot_urdf_path(
    #[pyo3(from_py_with = crate::convert::arg::text::robot)] robot: String,
) -> Result<String> {
    Ok(robot_urdf(robot_from_name(&robot)?)?.display().to_string())
}

/// The URDF text compiled into the extension (for the test suite).
#[pyfunction]
pub fn _embedded_urdf(
    #[pyo3(from_py_with = crate::convert::arg::text::robot)] robot: String,
) -> Result<&'static str> {
    Ok(embedded_urdf(robot_from_name(&robot)?))
}

// ---------------------------------------------------------------------------
// Surface
// ---------------------------------------------------------------------------

/// A rigid surface in the robot's base frame (z up): build one with the
/// static constructors.
#[pyclass(module = "perimo._core", name = "Surface", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PySurface {
    inner: Surface,
}

fn surface(inner: Surface) -> Result<PySurface> {
    guard(|| Ok(inner.validate()?))?;
    Ok(PySurface { inner })
}

#[pymethods]
impl PySurface {
    /// No surface (free space).
    #[staticmethod]
    fn none() -> PySurface {
        PySurface {
            inner: Surface::None,
        }
    }
    /// A horizontal table whose top is at `height` m.
    #[staticmethod]
    fn flat(
        #[pyo3(from_py_with = crate::convert::arg::float::height)] height: f64,
    ) -> Result<PySurface> {
        surface(Surface::Flat { height })
    }
    /// A plane through (`center`, `height`) with normal Ry(angle_y) Rx(angle_x) ẑ.
    #[staticmethod]
    #[pyo3(
        signature = (height, angle_x_rad=0.0, angle_y_rad=0.0, center=[0.0, 0.0]),
        text_signature = "(height, angle_x_rad=0.0, angle_y_rad=0.0, center=(0.0, 0.0))"
    )]
    fn tilted(
        #[pyo3(from_py_with = crate::convert::arg::float::height)] height: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::angle_x_rad)] angle_x_rad: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::angle_y_rad)] angle_y_rad: f64,
        #[pyo3(from_py_with = crate::convert::arg::pair::center)] center: [f64; 2],
    ) -> Result<PySurface> {
        surface(Surface::Tilted {
            height,
            angle_x_rad,
            angle_y_rad,
            center,
        })
    }
    /// A horizontal cylinder whose highest line is at `top_height`.
    #[staticmethod]
    #[pyo3(
        signature = (radius, top_height, center=[0.0, 0.0], axis_yaw_rad=0.0),
        text_signature = "(radius, top_height, center=(0.0, 0.0), axis_yaw_rad=0.0)"
    )]
    fn cylinder(
        #[pyo3(from_py_with = crate::convert::arg::float::radius)] radius: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::top_height)] top_height: f64,
        #[pyo3(from_py_with = crate::convert::arg::pair::center)] center: [f64; 2],
        #[pyo3(from_py_with = crate::convert::arg::float::axis_yaw_rad)] axis_yaw_rad: f64,
    ) -> Result<PySurface> {
        surface(Surface::Cylinder {
            radius,
            axis_yaw_rad,
            center,
            top_height,
        })
    }
    /// A sphere whose top is at (`center`, `top_height`).
    #[staticmethod]
    #[pyo3(
        signature = (radius, top_height, center=[0.0, 0.0]),
        text_signature = "(radius, top_height, center=(0.0, 0.0))"
    )]
    fn sphere(
        #[pyo3(from_py_with = crate::convert::arg::float::radius)] radius: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::top_height)] top_height: f64,
        #[pyo3(from_py_with = crate::convert::arg::pair::center)] center: [f64; 2],
    ) -> Result<PySurface> {
        surface(Surface::Sphere {
            radius,
            center,
            top_height,
        })
    }
    /// A table at `height` for x < `edge_x`, `height + step_height` beyond.
    #[staticmethod]
    fn step(
        #[pyo3(from_py_with = crate::convert::arg::float::height)] height: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::step_height)] step_height: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::edge_x)] edge_x: f64,
    ) -> Result<PySurface> {
        surface(Surface::Step {
            height,
            step_height,
            edge_x,
        })
    }
    /// A flat table at `height + amplitude sin(2π t / period_s)`.
    #[staticmethod]
    fn moving(
        #[pyo3(from_py_with = crate::convert::arg::float::height)] height: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::amplitude)] amplitude: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::period_s)] period_s: f64,
    ) -> Result<PySurface> {
        surface(Surface::Moving {
            height,
            amplitude,
            period_s,
        })
    }

    /// Height of the surface at (x, y) at time t, or None where there is none.
    #[pyo3(signature = (x, y, t=0.0))]
    fn height_at(
        &self,
        #[pyo3(from_py_with = crate::convert::arg::float::x)] x: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::y)] y: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::t)] t: f64,
    ) -> Option<f64> {
        self.inner.height_at(x, y, t)
    }

    /// Outward unit normal at (x, y, t), shape (3,), or None.
    #[pyo3(signature = (x, y, t=0.0))]
    fn normal_at<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::convert::arg::float::x)] x: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::y)] y: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::t)] t: f64,
    ) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.normal_at(x, y, t).map(|n| out1(py, &n))
    }

    /// The surface as a dict (the configuration's form).
    fn to_dict<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, &self.inner)
    }

    fn __repr__(&self) -> String {
        let body = match &self.inner {
            Surface::None => "none()".to_owned(),
            Surface::Flat { height } => format!("flat(height={})", f(*height)),
            Surface::Tilted {
                height,
                angle_x_rad,
                angle_y_rad,
                center,
            } => format!(
                "tilted(height={height}, angle_x_rad={angle_x_rad}, angle_y_rad={angle_y_rad}, center=({}, {}))",
                center[0], center[1]
            ),
            Surface::Cylinder {
                radius,
                axis_yaw_rad,
                center,
                top_height,
            } => format!(
                "cylinder(radius={radius}, top_height={top_height}, center=({}, {}), axis_yaw_rad={axis_yaw_rad})",
                center[0], center[1]
            ),
            Surface::Sphere {
                radius,
                center,
                top_height,
            } => format!(
                "sphere(radius={radius}, top_height={top_height}, center=({}, {}))",
                center[0], center[1]
            ),
            Surface::Step {
                height,
                step_height,
                edge_x,
            } => format!("step(height={height}, step_height={step_height}, edge_x={edge_x})"),
            Surface::Moving {
                height,
                amplitude,
                period_s,
            } => format!("moving(height={height}, amplitude={amplitude}, period_s={period_s})"),
            other => format!("{other:?}"),
        };
        format!("Surface.{body}")
    }
}

// ---------------------------------------------------------------------------
// RobotState
// ---------------------------------------------------------------------------

/// What the robot reports after a step (a snapshot).
#[pyclass(module = "perimo._core", name = "RobotState", frozen)]
pub struct PyRobotState {
    inner: RobotState,
}

#[pymethods]
impl PyRobotState {
    /// Simulation time, s.
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time
    }
    /// Joint angles, rad, shape (7,).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.q)
    }
    /// Joint velocities, rad/s, shape (7,).
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.qd)
    }
    /// tool_tip position, m, base frame, shape (3,).
    #[getter]
    fn tool_position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.tool_position)
    }
    /// tool_tip orientation, unit quaternion (x, y, z, w), as ROS, Foxglove, scipy
    /// and `read_log` order it.
    #[getter]
    fn tool_orientation<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.tool_orientation)
    }
    /// tool_tip twist: linear (m/s) then angular (rad/s), shape (6,).
    #[getter]
    fn tool_velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.tool_velocity)
    }
    /// Measured wrench on the tool, base axes: force N, torque N m, shape (6,).
    #[getter]
    fn wrench_base<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.wrench_base)
    }
    /// The same in ft_sensor axes, shape (6,).
    #[getter]
    fn wrench_sensor<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.wrench_sensor)
    }
    /// The ideal (noise-free) wrench_base, shape (6,).
    #[getter]
    fn wrench_true_base<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.wrench_true_base)
    }
    /// Sponge compression, m.
    #[getter]
    fn sponge_compression_m(&self) -> f64 {
        self.inner.sponge_compression_m
    }
    /// Whether the sponge touches the surface.
    #[getter]
    fn in_contact(&self) -> bool {
        self.inner.in_contact
    }
    /// The state as a dict of floats, lists and bools.
    fn to_dict<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, &self.inner)
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "RobotState(time={}, tool_position={}, wrench_base={}, sponge_compression_m={}, in_contact={})",
            f(s.time),
            fl(&s.tool_position),
            fl(&s.wrench_base),
            f(s.sponge_compression_m),
            if s.in_contact { "True" } else { "False" },
        )
    }
}

// ---------------------------------------------------------------------------
// World
// ---------------------------------------------------------------------------

/// The simulated robot and its environment: one `step_*` call per control
/// cycle advances 1 / rate_hz s; `run_*` runs many steps with the GIL released.
#[pyclass(module = "perimo._core", name = "World")]
pub struct PyWorld {
    inner: World,
}

/// Column-stacked record of a run.
struct Record {
    n: usize,
    time: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    tool_position: Vec<f64>,
    tool_orientation: Vec<f64>,
    tool_velocity: Vec<f64>,
    wrench_base: Vec<f64>,
    wrench_sensor: Vec<f64>,
    wrench_true_base: Vec<f64>,
    sponge_compression_m: Vec<f64>,
    in_contact: Vec<bool>,
}

impl Record {
    fn with_capacity(n: usize) -> Self {
        Self {
            n: 0,
            time: Vec::with_capacity(n),
            q: Vec::with_capacity(n * DOF),
            qd: Vec::with_capacity(n * DOF),
            tool_position: Vec::with_capacity(n * 3),
            tool_orientation: Vec::with_capacity(n * 4),
            tool_velocity: Vec::with_capacity(n * 6),
            wrench_base: Vec::with_capacity(n * 6),
            wrench_sensor: Vec::with_capacity(n * 6),
            wrench_true_base: Vec::with_capacity(n * 6),
            sponge_compression_m: Vec::with_capacity(n),
            in_contact: Vec::with_capacity(n),
        }
    }

    fn push(&mut self, s: &RobotState) {
        self.n += 1;
        self.time.push(s.time);
        self.q.extend_from_slice(&s.q);
        self.qd.extend_from_slice(&s.qd);
        self.tool_position.extend_from_slice(&s.tool_position);
        self.tool_orientation.extend_from_slice(&s.tool_orientation);
        self.tool_velocity.extend_from_slice(&s.tool_velocity);
        self.wrench_base.extend_from_slice(&s.wrench_base);
        self.wrench_sensor.extend_from_slice(&s.wrench_sensor);
        self.wrench_true_base.extend_from_slice(&s.wrench_true_base);
        self.sponge_compression_m.push(s.sponge_compression_m);
        self.in_contact.push(s.in_contact);
    }

    fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let n = self.n;
        let d = PyDict::new(py);
        d.set_item("time", PyArray1::from_vec(py, self.time))?;
        d.set_item("q", out2(py, self.q, n, DOF))?;
        d.set_item("qd", out2(py, self.qd, n, DOF))?;
        d.set_item("tool_position", out2(py, self.tool_position, n, 3))?;
        d.set_item("tool_orientation", out2(py, self.tool_orientation, n, 4))?;
        d.set_item("tool_velocity", out2(py, self.tool_velocity, n, 6))?;
        d.set_item("wrench_base", out2(py, self.wrench_base, n, 6))?;
        d.set_item("wrench_sensor", out2(py, self.wrench_sensor, n, 6))?;
        d.set_item("wrench_true_base", out2(py, self.wrench_true_base, n, 6))?;
        d.set_item(
            "sponge_compression_m",
            PyArray1::from_vec(py, self.sponge_compression_m),
        )?;
        d.set_item("in_contact", PyArray1::from_vec(py, self.in_contact))?;
        Ok(d)
    }
}

fn control_from(obj: &Bound<'_, PyAny>, robot: RobotModel) -> Result<ControlMode> {
    if let Ok(name) = obj.extract::<String>() {
        if name == "default" {
            return Ok(robot.default_control_mode());
        }
        return name
            .parse::<perimo_sim::ArmControl>()
            .map(perimo_sim::ArmControl::mode)
            .map_err(|_| {
                Error::Param(format!(
                    "unknown control `{name}`, expected default, joint_position, \
                     torque_impedance, or a dict such as {{'JointPosition': {{...}}}}"
                ))
            });
    }
    from_json_value(to_value(obj, "control")?, "control")
}

fn check_rows(steps: usize) -> Result<()> {
    if steps > 10_000_000 {
        return Err(Error::Param(format!(
            "at most 10000000 steps per call, got {steps}"
        )));
    }
    Ok(())
}

impl PyWorld {
    fn run(&mut self, py: Python<'_>, commands: Vec<Command>) -> Result<Record> {
        let world = &mut self.inner;
        detached(py, move || {
            let mut rec = Record::with_capacity(commands.len());
            for c in &commands {
                world.step(c)?;
                rec.push(world.state());
            }
            Ok(rec)
        })
    }
}

#[pymethods]
impl PyWorld {
    /// The simulated `robot` ("kuka-lwr4", "armar3", "cbi") at `rate_hz`
    /// over `surface` (None: a flat table at the robot's wiping centre).
    /// `control`: None (the robot's paper mode), "joint_position",
    /// "torque_impedance", or a dict as in `config`. `sponge`, `sensor`:
    /// dicts overriding SpongeParams / SensorParams fields. With
    /// `urdf_path`, `base_link` and `flange_link`: `tool_mount` (6,), the
    /// sensor's mounting face x y z roll pitch yaw in the flange frame, and
    /// `package_dirs` where `package://` meshes are looked up.
    #[new]
    #[pyo3(
        signature = (
            robot=String::from("kuka-lwr4"), surface=None, rate_hz=500.0, *, control=None,
            substeps=1, solver_iterations=1, initial_q=None, urdf_path=None, sponge=None,
            sensor=None, seed=0, base_link=None, flange_link=None, tool_mount=None,
            package_dirs=Vec::new()
        ),
        text_signature = "(robot='kuka-lwr4', surface=None, rate_hz=500.0, *, control=None, \
            substeps=1, solver_iterations=1, initial_q=None, urdf_path=None, sponge=None, \
            sensor=None, seed=0, base_link=None, flange_link=None, tool_mount=None, \
            package_dirs=[])"
    )]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        #[pyo3(from_py_with = crate::convert::arg::text::robot)] robot: String,
        #[pyo3(from_py_with = crate::convert::arg::class::opt_surface)] surface: Option<
            PyRef<'_, PySurface>,
        >,
        #[pyo3(from_py_with = crate::convert::arg::float::rate_hz)] rate_hz: f64,
        control: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::convert::arg::int::substeps)] substeps: i128,
        #[pyo3(from_py_with = crate::convert::arg::int::solver_iterations)] solver_iterations: i128,
        initial_q: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::convert::arg::opt_path::urdf_path)] urdf_path: Option<PathBuf>,
        sponge: Option<&Bound<'_, PyDict>>,
        sensor: Option<&Bound<'_, PyDict>>,
        #[pyo3(from_py_with = crate::convert::arg::int::seed)] seed: i128,
        base_link: Option<String>,
        flange_link: Option<String>,
        tool_mount: Option<&Bound<'_, PyAny>>,
        package_dirs: Vec<PathBuf>,
    ) -> Result<Self> {
        let substeps: u32 = crate::convert::count(substeps, "substeps")?;
        let solver_iterations: u32 = crate::convert::count(solver_iterations, "solver_iterations")?;
        let seed: u64 = crate::convert::count(seed, "seed")?;
        let model = robot_from_name(&robot)?;
        let mut cfg = SimConfig::for_robot(model);
        let surface_given = surface.as_ref().map(|_| ());
        if let Some(s) = surface {
            cfg.surface = s.inner.clone();
        }
        cfg.rate_hz = rate_hz;
        if let Some(c) = control {
            cfg.control = control_from(c, model)?;
        }
        cfg.substeps = substeps;
        cfg.solver_iterations = solver_iterations;
        if let Some(q) = initial_q {
            cfg.initial_q = Some(fixed::<DOF>(q, "initial_q")?);
        }
        if tool_mount.is_some() && (base_link.is_none() || flange_link.is_none()) {
            return Err(Error::Param(
                "`tool_mount` goes with `urdf_path`, `base_link` and `flange_link`".into(),
            ));
        }
        if !package_dirs.is_empty() && urdf_path.is_none() {
            return Err(Error::Param("`package_dirs` goes with `urdf_path`".into()));
        }
        match (urdf_path, base_link, flange_link) {
            (None, None, None) => {}
            // An arm from its URDF: placed by perimo-sim (the wiping centre,
            // a posture with the tool down), the table under the centre.
            (Some(path), Some(base), Some(flange)) => {
                let mut spec = ArmSpec::new(path, &base, &flange);
                if let Some(m) = tool_mount {
                    spec.tool_mount = fixed::<6>(m, "tool_mount")?;
                }
                spec.package_dirs = package_dirs;
                let placed = detached(py, move || Ok(SimConfig::for_arm(spec)?))?;
                cfg.robot = placed.robot;
                cfg.wiping_center = placed.wiping_center;
                if cfg.initial_q.is_none() {
                    cfg.initial_q = placed.initial_q;
                }
                if surface_given.is_none() {
                    cfg.surface = placed.surface;
                }
                if control.is_none() {
                    cfg.control = placed.control;
                }
            }
            // A file with the presets' names: placed as `robot`.
            (Some(path), None, None) => {
                let mut spec = ArmSpec::new(path, "base_link", "flange");
                spec.package_dirs = package_dirs;
                cfg.robot = spec.into();
                cfg.wiping_center = Some(model.nominal_wiping_center());
                cfg.initial_q.get_or_insert(model.home_configuration());
            }
            _ => {
                return Err(Error::Param(
                    "`base_link` and `flange_link` go together, with `urdf_path`".into(),
                ));
            }
        }

        cfg.sponge = config_from_kwargs(&SpongeParams::default(), sponge, "sponge")?;
        cfg.sensor = config_from_kwargs(&SensorParams::default(), sensor, "sensor")?;
        cfg.seed = seed;
        let inner = detached(py, move || Ok(World::new(cfg)?))?;
        Ok(Self { inner })
    }

    /// A world from a full configuration dict (the form `config` returns).
    #[staticmethod]
    fn from_config(py: Python<'_>, config: &Bound<'_, PyAny>) -> Result<Self> {
        let cfg: SimConfig = from_json_value(to_value(config, "config")?, "world config")?;
        let inner = detached(py, move || Ok(World::new(cfg)?))?;
        Ok(Self { inner })
    }

    /// One control period with joint position targets `q` (7,), rad.
    fn step_joint_position(&mut self, q: &Bound<'_, PyAny>) -> Result<()> {
        let q = fixed::<DOF>(q, "q")?;
        guard(|| Ok(self.inner.step(&Command::JointPosition { q })?))
    }

    /// One control period with a Cartesian impedance target at the tool tip:
    /// `position` (3,) m, `orientation` (4,) unit quaternion (x, y, z, w),
    /// `stiffness` (6,) N/m and N m/rad (None: 1000 and 50),
    /// `damping_ratio`, `feedforward_wrench` (6,) N, N m (None: zero).
    #[pyo3(signature = (position, orientation, stiffness=None, damping_ratio=0.7, feedforward_wrench=None))]
    fn step_impedance(
        &mut self,
        position: &Bound<'_, PyAny>,
        orientation: &Bound<'_, PyAny>,
        stiffness: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::convert::arg::float::damping_ratio)] damping_ratio: f64,
        feedforward_wrench: Option<&Bound<'_, PyAny>>,
    ) -> Result<()> {
        let mut cmd = ImpedanceCommand::hold(
            fixed::<3>(position, "position")?,
            fixed::<4>(orientation, "orientation")?,
        );
        if let Some(k) = stiffness {
            cmd.stiffness = fixed::<6>(k, "stiffness")?;
        }
        cmd.damping_ratio = damping_ratio;
        if let Some(w) = feedforward_wrench {
            cmd.feedforward_wrench = fixed::<6>(w, "feedforward_wrench")?;
        }
        guard(|| Ok(self.inner.step(&Command::CartesianImpedance(cmd))?))
    }

    /// `steps` control periods with joint targets `q`, (7,) held or (steps, 7),
    /// GIL released. Returns a dict of arrays, one row per step (keys as
    /// RobotState's attributes).
    fn run_joint_position<'py>(
        &mut self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::convert::arg::int::steps)] steps: i128,
        q: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyDict>> {
        let steps: usize = crate::convert::count(steps, "steps")?;
        check_rows(steps)?;
        let q = rows_or_broadcast(q, "q", steps, DOF)?;
        let commands = q
            .chunks_exact(DOF)
            .map(|r| {
                let mut q = [0.0; DOF];
                q.copy_from_slice(r);
                Command::JointPosition { q }
            })
            .collect();
        let rec = self.run(py, commands)?;
        Ok(rec.into_dict(py)?)
    }

    /// `steps` control periods under Cartesian impedance targets, GIL
    /// released: each argument is one row held for every step or one row per
    /// step ((steps, k)). Returns a dict of arrays as `run_joint_position`.
    #[pyo3(signature = (steps, position, orientation, stiffness=None, damping_ratio=0.7, feedforward_wrench=None))]
    #[allow(clippy::too_many_arguments)]
    fn run_impedance<'py>(
        &mut self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::convert::arg::int::steps)] steps: i128,
        position: &Bound<'py, PyAny>,
        orientation: &Bound<'py, PyAny>,
        stiffness: Option<&Bound<'py, PyAny>>,
        #[pyo3(from_py_with = crate::convert::arg::float::damping_ratio)] damping_ratio: f64,
        feedforward_wrench: Option<&Bound<'py, PyAny>>,
    ) -> Result<Bound<'py, PyDict>> {
        let steps: usize = crate::convert::count(steps, "steps")?;
        check_rows(steps)?;
        let hold = ImpedanceCommand::hold([0.0; 3], [0.0, 0.0, 0.0, 1.0]);
        let p = rows_or_broadcast(position, "position", steps, 3)?;
        let o = rows_or_broadcast(orientation, "orientation", steps, 4)?;
        let k = match stiffness {
            Some(k) => rows_or_broadcast(k, "stiffness", steps, 6)?,
            None => hold.stiffness.repeat(steps),
        };
        let w = match feedforward_wrench {
            Some(w) => rows_or_broadcast(w, "feedforward_wrench", steps, 6)?,
            None => vec![0.0; steps * 6],
        };
        let commands = (0..steps)
            .map(|i| {
                let mut c = hold;
                c.position.copy_from_slice(&p[i * 3..i * 3 + 3]);
                c.orientation.copy_from_slice(&o[i * 4..i * 4 + 4]);
                c.stiffness.copy_from_slice(&k[i * 6..i * 6 + 6]);
                c.feedforward_wrench.copy_from_slice(&w[i * 6..i * 6 + 6]);
                c.damping_ratio = damping_ratio;
                Command::CartesianImpedance(c)
            })
            .collect();
        let rec = self.run(py, commands)?;
        Ok(rec.into_dict(py)?)
    }

    /// Teleports the arm to joint angles `q` (7,) at rest.
    fn set_configuration(&mut self, q: &Bound<'_, PyAny>) -> Result<()> {
        let q = fixed::<DOF>(q, "q")?;
        guard(|| Ok(self.inner.set_configuration(&q)?))
    }

    /// Replaces the surface.
    fn set_surface(
        &mut self,
        #[pyo3(from_py_with = crate::convert::arg::class::surface)] surface: PyRef<'_, PySurface>,
    ) -> Result<()> {
        let s = surface.inner.clone();
        guard(|| Ok(self.inner.set_surface(s)?))
    }

    /// The coach's push (3,) N, base frame, from the next step on.
    fn set_external_force(&mut self, force: &Bound<'_, PyAny>) -> Result<()> {
        let f = fixed::<3>(force, "force")?;
        guard(|| Ok(self.inner.set_external_force(f)?))
    }

    /// Rebuilds the world at t = 0 (keeping the current surface).
    fn reset(&mut self, py: Python<'_>) -> Result<()> {
        let world = &mut self.inner;
        detached(py, move || Ok(world.reset()?))
    }

    /// Pose of the tool tip as the (f32) physics places it, 4x4.
    fn simulated_tool_tip_pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let m = self.inner.simulated_tool_tip_pose().to_homogeneous();
        let v: Vec<f64> = (0..4)
            .flat_map(|r| (0..4).map(move |c| (r, c)))
            .map(|(r, c)| m[(r, c)])
            .collect();
        out2(py, v, 4, 4)
    }

    /// The state after the last step.
    #[getter]
    fn state(&self) -> PyRobotState {
        PyRobotState {
            inner: *self.inner.state(),
        }
    }
    /// Simulation time, s.
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }
    /// Control period, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt()
    }
    /// Control rate, Hz.
    #[getter]
    fn rate_hz(&self) -> f64 {
        self.inner.config().rate_hz
    }
    /// The robot's name.
    #[getter]
    fn robot(&self) -> String {
        self.inner.config().robot.name()
    }
    /// The current surface.
    #[getter]
    fn surface(&self) -> PySurface {
        PySurface {
            inner: self.inner.config().surface.clone(),
        }
    }
    /// The robot's home configuration, rad, shape (7,).
    #[getter]
    fn home_configuration<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.home_configuration())
    }
    /// Joint limits [lower, upper], rad, shape (7, 2).
    #[getter]
    fn joint_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let v: Vec<f64> = self.inner.kinematics().limits().concat();
        out2(py, v, DOF, 2)
    }
    /// The URDF file in use.
    #[getter]
    fn urdf_path(&self) -> String {
        self.inner.config().urdf().display().to_string()
    }
    /// The full configuration, as a dict (`World.from_config` takes it).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, self.inner.config())
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let c = self.inner.config();
        format!(
            "World(robot={:?}, surface={}, rate_hz={}, control={}, substeps={}; time={})",
            c.robot.name(),
            PySurface {
                inner: c.surface.clone()
            }
            .__repr__(),
            f(c.rate_hz),
            py_repr(py, &c.control),
            c.substeps,
            f(self.inner.time()),
        )
    }
}

// ---------------------------------------------------------------------------
// Simulated people
// ---------------------------------------------------------------------------
