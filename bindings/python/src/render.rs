//! `_core.Renderer`: frames of a blimp env for `render_mode="rgb_array"`,
//! drawn by `blimpsim::render` (MuJoCo's renderer on an OSMesa context).
//!
//! Unsendable: a GL context is current on one thread, so the renderer
//! stays on the thread that made it (PyO3 raises if another thread uses it).

use crate::env::Env;
use crate::errors::{chain, error};
use blimpsim::mujoco::Model;
use blimpsim::render::{camera_for, Bounds, CameraKind, Quality, Renderer as RustRenderer};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;

#[pyclass(module = "blimpsim._core", name = "Renderer", unsendable)]
pub struct Renderer {
    inner: RustRenderer,
    camera: CameraKind,
    overlay: bool,
}

#[pymethods]
impl Renderer {
    /// A `width` x `height` renderer of the MJCF at `model` seen by
    /// `camera` ("follow", "orbit", "top", "side").
    #[new]
    #[pyo3(signature = (model, width = 640, height = 480, camera = "follow", overlay = true))]
    fn new(
        py: Python<'_>,
        model: std::path::PathBuf,
        width: i64,
        height: i64,
        camera: &str,
        overlay: bool,
    ) -> PyResult<Self> {
        let side = |v: i64, name: &str| -> PyResult<u32> {
            let max = blimpsim::mujoco::MAX_OFFSCREEN_SIDE;
            if v < 1 || v > i64::from(max) {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "{name} must be in [1, {max}] pixels, got {v}"
                )));
            }
            Ok(v as u32)
        };
        let (w, h) = (side(width, "width")?, side(height, "height")?);
        let camera: CameraKind = camera.parse().map_err(|e: blimpsim::render::RenderError| {
            pyo3::exceptions::PyValueError::new_err(format!("camera: {e}"))
        })?;
        let m = Model::from_xml_path(&model).map_err(|e| error(py, "ConfigError", chain(&e)))?;
        let inner = RustRenderer::new(&m, w, h, Quality::default()).map_err(|e| error(py, "BlimpError", chain(&e)))?;
        Ok(Renderer { inner, camera, overlay })
    }

    /// The frame of `env`'s current state, (height, width, 3) uint8.
    fn draw<'py>(&mut self, py: Python<'py>, env: PyRef<'_, Env>) -> PyResult<Bound<'py, PyAny>> {
        let frame = env.frame(py)?.ok_or_else(|| error(py, "BlimpError", "only the blimp environments render"))?;
        let bounds = Bounds::around(frame.waypoints_m.iter().copied().chain(std::iter::once(frame.position_m)));
        let cam = camera_for(self.camera, &bounds, &frame, 0.0, self.inner.aspect(), self.inner.fovy_deg());
        let (h, w) = (self.inner.height() as usize, self.inner.width() as usize);
        let (pixels, _dropped) =
            self.inner.draw(&frame, &cam, self.overlay).map_err(|e| error(py, "BlimpError", chain(&e)))?;
        Ok(PyArray1::from_slice(py, pixels).reshape([h, w, 3])?.into_any())
    }
}
