//! The coaching laws of perimo-adapt (§4, §5.3, §5.4): force (26), position
//! error (32), marker field (27), gestures (28)-(36) and the joint-space
//! map (37), and `apply_coaching` (25), which feeds an error to the
//! regression.

use numpy::PyArray1;
use perimo_adapt::{
    ForceCoaching, GestureConfig, GestureCoupling, GestureFrame, GestureKind, Hand, JointSpaceMap,
    MarkerField, PositionErrorCoaching, apply_coaching as adapt_apply,
    gesture_coupling as coupling,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{all_finite, array, config_from_kwargs, f, fixed, out1, py_repr, to_py};
use crate::dmp::{PyDmp, PyIlwr};
use crate::error::{Error, Result, guard};
use crate::kinematics::PyKinematics;

fn dof_arg(dof: i128) -> Result<usize> {
    let d: u64 = crate::convert::count(dof, "dof")?;
    if d == 0 || d > 1024 {
        return Err(Error::Param(format!("`dof` must be in 1..=1024, got {d}")));
    }
    Ok(d as usize)
}

/// Force coaching, eq. (26): `e_j = k_l F_j` on the coached DOFs
/// (`selection`, default x and y), outside a dead band of `deadband_n +
/// friction_coefficient * |F_contact|` (the force on the other DOFs), so
/// that contact and wiping friction do not coach. `F` is the force the
/// coach exerts on the tool, base frame. Keyword arguments: the fields of
/// `config`.
#[pyclass(module = "perimo._core", name = "ForceCoaching")]
pub struct PyForceCoaching {
    inner: ForceCoaching,
}

#[pymethods]
impl PyForceCoaching {
    #[new]
    #[pyo3(signature = (dof=3, **config))]
    fn new(
        #[pyo3(from_py_with = crate::convert::arg::int::dof)] dof: i128,
        config: Option<&Bound<'_, PyDict>>,
    ) -> Result<Self> {
        let dof = dof_arg(dof)?;
        let inner: ForceCoaching =
            config_from_kwargs(&ForceCoaching::new(dof), config, "force coaching config")?;
        guard(|| Ok(inner.validate(dof)?))?;
        Ok(Self { inner })
    }

    /// The coaching error `e` of eq. (26) for the measured coaching `force`,
    /// shape (dof,), or (N, dof) for N samples; 0 where nothing is coached.
    fn error<'py>(&self, py: Python<'py>, force: &Bound<'py, PyAny>) -> Result<Bound<'py, PyAny>> {
        let d = self.inner.selection.len();
        let a = array(force, "force")?;
        let (n, one) = crate::convert::vector_or_rows(&a, "force", d)?;
        all_finite(&a.data, "force")?;
        let mut out = vec![0.0; n * d];
        guard(|| {
            for (fr, o) in a.data.chunks(d).zip(out.chunks_mut(d)) {
                self.inner.error(fr, o)?;
            }
            Ok(())
        })?;
        Ok(crate::convert::out_like(py, out, n, d, one))
    }

    /// Number of DOFs.
    #[getter]
    fn dof(&self) -> usize {
        self.inner.selection.len()
    }
    /// The parameters (selection, k_l, deadband_n, friction_coefficient).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, &self.inner)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let c = &self.inner;
        format!(
            "ForceCoaching(dof={}, selection={}, k_l={}, deadband_n={}, friction_coefficient={})",
            c.selection.len(),
            py_repr(py, &c.selection),
            f(c.k_l),
            f(c.deadband_n),
            f(c.friction_coefficient)
        )
    }
}

/// Position-error coaching, eq. (32): the robot is compliant on the coached
/// DOFs (`selection`, default x), the coach moves it, and `e_j = gain *
/// (x_act - x_des)` beyond a dead band `deadband_m` becomes the error (the
/// sign that makes the motion follow the coach, as in Fig. 8).
#[pyclass(module = "perimo._core", name = "PositionErrorCoaching")]
pub struct PyPositionErrorCoaching {
    inner: PositionErrorCoaching,
}

#[pymethods]
impl PyPositionErrorCoaching {
    #[new]
    #[pyo3(signature = (dof=3, **config))]
    fn new(
        #[pyo3(from_py_with = crate::convert::arg::int::dof)] dof: i128,
        config: Option<&Bound<'_, PyDict>>,
    ) -> Result<Self> {
        let dof = dof_arg(dof)?;
        let inner: PositionErrorCoaching = config_from_kwargs(
            &PositionErrorCoaching::new(dof),
            config,
            "position error coaching config",
        )?;
        guard(|| Ok(inner.validate(dof)?))?;
        Ok(Self { inner })
    }

    /// The error of eq. (32) from the `desired` and `actual` positions,
    /// shape (dof,), or (N, dof) both.
    fn error<'py>(
        &self,
        py: Python<'py>,
        desired: &Bound<'py, PyAny>,
        actual: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyAny>> {
        let d = self.inner.selection.len();
        let a = array(desired, "desired")?;
        let b = array(actual, "actual")?;
        let (n, one) = crate::convert::vector_or_rows(&a, "desired", d)?;
        if b.shape != a.shape {
            return Err(Error::Shape {
                what: "actual".into(),
                expected: crate::error::shape_str(&a.shape),
                got: b.shape,
            });
        }
        all_finite(&a.data, "desired")?;
        all_finite(&b.data, "actual")?;
        let mut out = vec![0.0; n * d];
        guard(|| {
            for ((x, y), o) in a
                .data
                .chunks(d)
                .zip(b.data.chunks(d))
                .zip(out.chunks_mut(d))
            {
                self.inner.error(x, y, o)?;
            }
            Ok(())
        })?;
        Ok(crate::convert::out_like(py, out, n, d, one))
    }

    /// Number of DOFs.
    #[getter]
    fn dof(&self) -> usize {
        self.inner.selection.len()
    }
    /// The parameters (selection, gain, deadband_m).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, &self.inner)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let c = &self.inner;
        format!(
            "PositionErrorCoaching(dof={}, selection={}, gain={}, deadband_m={})",
            c.selection.len(),
            py_repr(py, &c.selection),
            f(c.gain),
            f(c.deadband_m)
        )
    }
}

/// The marker field of eq. (27): with `p` the distance from the tool to
/// the nearest marker, `e = gain * (+-strength / p^2 - offset) / divisor`
/// for `p <= range` (+ when marker 1 is higher than marker 2: a push), else
/// 0; `p` is floored at `min_distance`. Defaults: the paper's constants
/// (range 0.1 m, strength 0.001 m^2, offset 0.1, divisor 40) and gain 100
/// (gain=1 is eq. (27) as printed).
#[pyclass(module = "perimo._core", name = "MarkerField")]
pub struct PyMarkerField {
    inner: MarkerField,
}

#[pymethods]
impl PyMarkerField {
    #[new]
    #[pyo3(signature = (**config))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> Result<Self> {
        let inner: MarkerField =
            config_from_kwargs(&MarkerField::default(), config, "marker field config")?;
        guard(|| Ok(inner.validate()?))?;
        Ok(Self { inner })
    }

    /// The error of eq. (27) for the tool at `tool` (3,) and the coach's
    /// `markers` (M, 3) (row 0 marker 1, row 1 marker 2; fewer than two: 0).
    fn error(&self, tool: &Bound<'_, PyAny>, markers: &Bound<'_, PyAny>) -> Result<f64> {
        let t: [f64; 3] = fixed(tool, "tool")?;
        let (m, rows) = crate::convert::matrix(markers, "markers", 3)?;
        let ms: Vec<[f64; 3]> = (0..rows)
            .map(|i| [m[3 * i], m[3 * i + 1], m[3 * i + 2]])
            .collect();
        guard(|| Ok(self.inner.error(&t, &ms)?))
    }

    /// The parameters (range, strength, offset, divisor, min_distance, gain).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, &self.inner)
    }

    fn __repr__(&self) -> String {
        let c = &self.inner;
        format!(
            "MarkerField(range={}, strength={}, offset={}, divisor={}, min_distance={}, gain={})",
            f(c.range),
            f(c.strength),
            f(c.offset),
            f(c.divisor),
            f(c.min_distance),
            f(c.gain)
        )
    }
}

/// The coach's gesture (§5.4, Fig. 11).
#[pyclass(
    eq,
    eq_int,
    frozen,
    hash,
    module = "perimo._core",
    name = "GestureKind",
    rename_all = "SCREAMING_SNAKE_CASE"
)]
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub enum PyGestureKind {
    /// No gesture recognised: no coaching, whatever the hands do.
    None,
    /// One finger: the pointed target becomes the new centre (goal).
    OneFingerPoint,
    /// Two fingers: pull the motion towards the hand.
    TwoFingerPull,
    /// A fist: push the motion away from the hand.
    FistPush,
    /// An open hand: slow the motion down.
    OpenHand,
}

impl PyGestureKind {
    fn to_adapt(self) -> GestureKind {
        match self {
            Self::None => GestureKind::None,
            Self::OneFingerPoint => GestureKind::OneFingerPoint,
            Self::TwoFingerPull => GestureKind::TwoFingerPull,
            Self::FistPush => GestureKind::FistPush,
            Self::OpenHand => GestureKind::OpenHand,
        }
    }
    fn from_adapt(k: GestureKind) -> Self {
        match k {
            GestureKind::OneFingerPoint => Self::OneFingerPoint,
            GestureKind::TwoFingerPull => Self::TwoFingerPull,
            GestureKind::FistPush => Self::FistPush,
            GestureKind::OpenHand => Self::OpenHand,
            _ => Self::None,
        }
    }
    fn name(self) -> &'static str {
        match self {
            Self::None => "NONE",
            Self::OneFingerPoint => "ONE_FINGER_POINT",
            Self::TwoFingerPull => "TWO_FINGER_PULL",
            Self::FistPush => "FIST_PUSH",
            Self::OpenHand => "OPEN_HAND",
        }
    }
    /// A GestureKind, or its name ("two_finger_pull", "two-finger-pull").
    fn extract(obj: &Bound<'_, PyAny>) -> Result<Self> {
        if let Ok(k) = obj.cast::<PyGestureKind>() {
            return Ok(*k.get());
        }
        let name: String = obj
            .extract()
            .map_err(|_| Error::Param("`kind` must be a GestureKind or a gesture name".into()))?;
        Ok(match name.to_lowercase().replace('-', "_").as_str() {
            "none" => Self::None,
            "one_finger_point" => Self::OneFingerPoint,
            "two_finger_pull" => Self::TwoFingerPull,
            "fist_push" => Self::FistPush,
            "open_hand" => Self::OpenHand,
            other => {
                return Err(Error::Param(format!(
                    "`kind`: `{other}` is not one of none, one_finger_point, two_finger_pull, \
                     fist_push, open_hand"
                )));
            }
        })
    }
}

/// Which hand.
#[pyclass(
    eq,
    eq_int,
    frozen,
    hash,
    module = "perimo._core",
    name = "Hand",
    rename_all = "SCREAMING_SNAKE_CASE"
)]
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub enum PyHand {
    /// Left hand.
    Left,
    /// Right hand.
    Right,
}

impl PyHand {
    /// A Hand, or "left" / "right".
    fn extract(obj: &Bound<'_, PyAny>) -> Result<Self> {
        if let Ok(h) = obj.cast::<PyHand>() {
            return Ok(*h.get());
        }
        let name: String = obj
            .extract()
            .map_err(|_| Error::Param("`hand` must be a Hand, \"left\" or \"right\"".into()))?;
        match name.to_lowercase().as_str() {
            "left" => Ok(Self::Left),
            "right" => Ok(Self::Right),
            other => Err(Error::Param(format!(
                "`hand`: `{other}` is not left or right"
            ))),
        }
    }

    fn to_adapt(self) -> Hand {
        match self {
            Self::Left => Hand::Left,
            Self::Right => Hand::Right,
        }
    }

    fn from_adapt(h: Hand) -> Self {
        match h {
            Hand::Left => Self::Left,
            Hand::Right => Self::Right,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Self::Left => "LEFT",
            Self::Right => "RIGHT",
        }
    }
}

/// What the body tracker sees, base frame, m: both wrists and elbows, the
/// gesture, the pointed target (for ONE_FINGER_POINT) and, if the recogniser
/// says, the hand making the gesture (else the hand nearer the tool is the
/// active one).
#[pyclass(module = "perimo._core", name = "GestureFrame", frozen)]
pub struct PyGestureFrame {
    inner: GestureFrame,
}

#[pymethods]
impl PyGestureFrame {
    #[new]
    #[pyo3(signature = (left_wrist, left_elbow, right_wrist, right_elbow, kind=None, target=None, hand=None))]
    fn new(
        left_wrist: &Bound<'_, PyAny>,
        left_elbow: &Bound<'_, PyAny>,
        right_wrist: &Bound<'_, PyAny>,
        right_elbow: &Bound<'_, PyAny>,
        kind: Option<&Bound<'_, PyAny>>,
        target: Option<&Bound<'_, PyAny>>,
        hand: Option<&Bound<'_, PyAny>>,
    ) -> Result<Self> {
        let hand = hand.map(PyHand::extract).transpose()?;
        let lw: [f64; 3] = fixed(left_wrist, "left_wrist")?;
        let le: [f64; 3] = fixed(left_elbow, "left_elbow")?;
        let rw: [f64; 3] = fixed(right_wrist, "right_wrist")?;
        let re: [f64; 3] = fixed(right_elbow, "right_elbow")?;
        let kind = kind.map_or(Ok(PyGestureKind::None), PyGestureKind::extract)?;
        let target: [f64; 3] = match target {
            Some(t) => fixed(t, "target")?,
            None => lw,
        };
        for (v, what) in [
            (&lw, "left_wrist"),
            (&le, "left_elbow"),
            (&rw, "right_wrist"),
            (&re, "right_elbow"),
            (&target, "target"),
        ] {
            all_finite(v, what)?;
        }
        Ok(Self {
            inner: GestureFrame {
                left_wrist: lw,
                left_elbow: le,
                right_wrist: rw,
                right_elbow: re,
                kind: kind.to_adapt(),
                target,
                hand: hand.map(PyHand::to_adapt),
            },
        })
    }

    /// Left wrist x_w,L (3,).
    #[getter]
    fn left_wrist<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.left_wrist)
    }
    /// Left elbow x_e,L (3,).
    #[getter]
    fn left_elbow<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.left_elbow)
    }
    /// Right wrist x_w,R (3,).
    #[getter]
    fn right_wrist<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.right_wrist)
    }
    /// Right elbow x_e,R (3,).
    #[getter]
    fn right_elbow<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.right_elbow)
    }
    /// The gesture.
    #[getter]
    fn kind(&self) -> PyGestureKind {
        PyGestureKind::from_adapt(self.inner.kind)
    }
    /// The pointed target (3,) (the left wrist when none was given).
    #[getter]
    fn target<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.target)
    }
    /// The hand making the gesture, None if the frame does not say.
    #[getter]
    fn hand(&self) -> Option<PyHand> {
        self.inner.hand.map(PyHand::from_adapt)
    }

    fn __repr__(&self) -> String {
        let g = &self.inner;
        format!(
            "GestureFrame(left_wrist={}, left_elbow={}, right_wrist={}, right_elbow={}, \
             kind=GestureKind.{}, target={}, hand={})",
            crate::convert::fl(&g.left_wrist),
            crate::convert::fl(&g.left_elbow),
            crate::convert::fl(&g.right_wrist),
            crate::convert::fl(&g.right_elbow),
            PyGestureKind::from_adapt(g.kind).name(),
            crate::convert::fl(&g.target),
            g.hand.map_or("None".to_string(), |h| format!(
                "Hand.{}",
                PyHand::from_adapt(h).name()
            )),
        )
    }
}

/// Parameters of the gesture coupling, eqs. (28)-(31), (33)-(36); the
/// defaults are the paper's: gamma 10, eta 10 1/m, r_m 0.15 m, beta -10/pi,
/// xi_left = xi_right = 0.1 m; plus max_coupling (a safety limit on
/// ||C_y||, 10 = gamma: the normalised field stays below gamma s(0) < gamma,
/// so the default never binds),
/// slow_down_factor (open hand, 0.5) and goal_selection (DOFs that pointing
/// moves, x and y).
#[pyclass(module = "perimo._core", name = "GestureConfig")]
pub struct PyGestureConfig {
    inner: GestureConfig,
    dof: usize,
}

#[pymethods]
impl PyGestureConfig {
    #[new]
    #[pyo3(signature = (dof=3, **config))]
    fn new(
        #[pyo3(from_py_with = crate::convert::arg::int::dof)] dof: i128,
        config: Option<&Bound<'_, PyDict>>,
    ) -> Result<Self> {
        let dof = dof_arg(dof)?;
        let inner: GestureConfig =
            config_from_kwargs(&GestureConfig::new(dof), config, "gesture config")?;
        guard(|| Ok(inner.validate(dof)?))?;
        Ok(Self { inner, dof })
    }

    /// Number of DOFs of the DMP (at least 3, positions first).
    #[getter]
    fn dof(&self) -> usize {
        self.dof
    }
    /// The parameters.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, &self.inner)
    }

    fn __repr__(&self) -> String {
        let c = &self.inner;
        format!(
            "GestureConfig(dof={}, gamma={}, eta={}, r_m={}, beta={}, xi_left={}, xi_right={}, \
             max_coupling={}, slow_down_factor={})",
            self.dof,
            f(c.gamma),
            f(c.eta),
            f(c.r_m),
            f(c.beta),
            f(c.xi_left),
            f(c.xi_right),
            f(c.max_coupling),
            f(c.slow_down_factor)
        )
    }
}

/// The coupling term of eqs. (29)-(31) that `gesture_coupling` computed.
#[pyclass(module = "perimo._core", name = "GestureCoupling", frozen)]
pub struct PyGestureCoupling {
    inner: GestureCoupling,
}

#[pymethods]
impl PyGestureCoupling {
    /// C_y of eq. (29), normalised (see gesture_coupling), shape (3,).
    #[getter]
    fn c_y<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.c_y)
    }
    /// The active hand: the frame's gesturing hand, else the one nearer the tool.
    #[getter]
    fn hand(&self) -> PyHand {
        PyHand::from_adapt(self.inner.hand)
    }
    /// True for a pull (towards the hand), False for a push.
    #[getter]
    fn pull(&self) -> bool {
        self.inner.pull
    }
    /// Distance from the tool to the field centre ||o - x||, m.
    #[getter]
    fn distance(&self) -> f64 {
        self.inner.distance
    }
    /// The angle phi of eq. (30), rad.
    #[getter]
    fn angle(&self) -> f64 {
        self.inner.angle
    }

    fn __repr__(&self) -> String {
        let c = &self.inner;
        format!(
            "GestureCoupling(c_y={}, hand={}, pull={}, distance={}, angle={})",
            crate::convert::fl(&c.c_y),
            PyHand::from_adapt(c.hand).name(),
            if c.pull { "True" } else { "False" },
            f(c.distance),
            f(c.angle)
        )
    }
}

/// The gesture coupling of eqs. (29)-(31), (33)-(36) for the tool at `x`
/// (3,) moving at `xdot` (3,):
/// `C_y = gamma s(||o - x||) exp(-beta phi) / exp(max(0, -beta pi)) d`, the
/// printed field divided by the angle term's largest value over phi in
/// [0, pi] (e^10 for beta = -10/pi): a constant factor, so the ratios
/// between any two distances and angles are those of (29)-(31), and
/// ||C_y|| <= gamma s(0) < gamma. None without a recognised gesture (NONE:
/// tracked hands alone do not coach), for the gestures that are not a field
/// (one finger, open hand) and when the active hand's wrist and elbow
/// coincide.
#[pyfunction]
pub fn gesture_coupling(
    #[pyo3(from_py_with = crate::convert::arg::class::config)] config: PyRef<'_, PyGestureConfig>,
    #[pyo3(from_py_with = crate::convert::arg::class::frame)] frame: PyRef<'_, PyGestureFrame>,
    x: &Bound<'_, PyAny>,
    xdot: &Bound<'_, PyAny>,
) -> Result<Option<PyGestureCoupling>> {
    let x: [f64; 3] = fixed(x, "x")?;
    let xdot: [f64; 3] = fixed(xdot, "xdot")?;
    all_finite(&x, "x")?;
    all_finite(&xdot, "xdot")?;
    let c = guard(|| Ok(coupling(&config.inner, &frame.inner, &x, &xdot)?))?;
    Ok(c.map(|inner| PyGestureCoupling { inner }))
}

/// Task-space coaching of a joint-space DMP, eq. (37): `C_q = J^+(q) C_y`
/// with the damped pseudo-inverse `J^T (J J^T + damping^2 I)^-1` of the
/// position rows of the Jacobian of `kinematics`' chain.
#[pyclass(module = "perimo._core", name = "JointSpaceMap")]
pub struct PyJointSpaceMap {
    inner: JointSpaceMap,
    damping: f64,
}

#[pymethods]
impl PyJointSpaceMap {
    #[new]
    #[pyo3(signature = (kinematics, damping=0.0))]
    fn new(
        #[pyo3(from_py_with = crate::convert::arg::class::kinematics)] kinematics: PyRef<
            '_,
            PyKinematics,
        >,
        #[pyo3(from_py_with = crate::convert::arg::float::damping)] damping: f64,
    ) -> Result<Self> {
        let chain = kinematics.chain.clone();
        let inner = guard(|| Ok(JointSpaceMap::new(chain, damping)?))?;
        Ok(Self { inner, damping })
    }

    /// `C_q` (dof,) of eq. (37) at joint angles `q` (dof,) for a Cartesian
    /// coupling `c_y` (3,).
    fn map<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        c_y: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyArray1<f64>>> {
        let d = self.inner.chain().dof();
        let q = crate::convert::vector(q, "q", d)?;
        let c: [f64; 3] = fixed(c_y, "c_y")?;
        all_finite(&q, "q")?;
        all_finite(&c, "c_y")?;
        let mut out = vec![0.0; d];
        guard(|| Ok(self.inner.map(&q, &c, &mut out)?))?;
        Ok(out1(py, &out))
    }

    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.inner.chain().dof()
    }
    /// Damping of the pseudo-inverse, m.
    #[getter]
    fn damping(&self) -> f64 {
        self.damping
    }

    fn __repr__(&self) -> String {
        format!(
            "JointSpaceMap(dof={}, base_link={:?}, tip_link={:?}, damping={})",
            self.inner.chain().dof(),
            self.inner.chain().base_link(),
            self.inner.chain().tip_link(),
            f(self.damping)
        )
    }
}

/// Feeds a coaching error per DOF (`errors` (dof,), eq. (25)) to the
/// regression of `dmp` through `ilwr`, eqs. (13)-(14): only the kernels
/// active at the DMP's phase change; DOFs whose error is exactly 0 are left
/// alone.
#[pyfunction]
pub fn apply_coaching(
    mut dmp: PyRefMut<'_, PyDmp>,
    mut ilwr: PyRefMut<'_, PyIlwr>,
    errors: &Bound<'_, PyAny>,
) -> Result<()> {
    let e = crate::convert::vector(errors, "errors", dmp.inner.dof())?;
    all_finite(&e, "errors")?;
    guard(|| Ok(adapt_apply(&mut dmp.inner, &mut ilwr.inner, &e)?))
}
