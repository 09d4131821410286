//! Offscreen rendering with MuJoCo's own renderer (`mjv_` scene, `mjr_` OpenGL context) in an
//! EGL context that needs no display: Mesa's surfaceless platform, software-rasterised where the
//! machine has no GPU (Debian packages `libegl-dev` and `libgl1-mesa-dri`, in the README's set-up).
//!
//! EGL is opened at run time (`dlopen`), not linked, so the simulation needs no GL library and a
//! machine without one gets [`Error::Render`] from [`Renderer::new`], a one-line reason, instead
//! of a binary that does not start. MuJoCo loads its GL functions itself from the context made
//! current here. Each [`Renderer`] owns its EGL display connection, context, scene and MuJoCo GL
//! context (no global state), and is bound to the thread that made it: two threads render with
//! two renderers.

use super::{ffi, guarded, Data, Model};
use crate::error::{Error, Result};
use std::ffi::{c_char, c_int, c_void, CString};
use std::marker::PhantomData;
use std::sync::Arc;

/// The environment variable naming the EGL library to open (default `libEGL.so.1`): a missing
/// one simulates a machine without GL (tested).
pub const EGL_LIBRARY_VAR: &str = "SNAKEGAIT_EGL_LIBRARY";

const EGL_PLATFORM_SURFACELESS_MESA: u32 = 0x31DD;
const EGL_NONE: i32 = 0x3038;
const EGL_SURFACE_TYPE: i32 = 0x3033;
const EGL_PBUFFER_BIT: i32 = 0x0001;
const EGL_RENDERABLE_TYPE: i32 = 0x3040;
const EGL_OPENGL_BIT: i32 = 0x0008;
const EGL_RED_SIZE: i32 = 0x3024;
const EGL_GREEN_SIZE: i32 = 0x3023;
const EGL_BLUE_SIZE: i32 = 0x3022;
const EGL_DEPTH_SIZE: i32 = 0x3025;
const EGL_OPENGL_API: u32 = 0x30A2;
const RTLD_NOW: c_int = 2;
const RTLD_GLOBAL: c_int = 0x100;

extern "C" {
    fn dlopen(file: *const c_char, mode: c_int) -> *mut c_void;
    fn dlsym(handle: *mut c_void, name: *const c_char) -> *mut c_void;
    fn dlerror() -> *const c_char;
}

type GetPlatformDisplay = unsafe extern "C" fn(u32, *mut c_void, *const isize) -> *mut c_void;
type Initialize = unsafe extern "C" fn(*mut c_void, *mut i32, *mut i32) -> u32;
type ChooseConfig =
    unsafe extern "C" fn(*mut c_void, *const i32, *mut *mut c_void, i32, *mut i32) -> u32;
type BindApi = unsafe extern "C" fn(u32) -> u32;
type CreateContext =
    unsafe extern "C" fn(*mut c_void, *mut c_void, *mut c_void, *const i32) -> *mut c_void;
type MakeCurrent = unsafe extern "C" fn(*mut c_void, *mut c_void, *mut c_void, *mut c_void) -> u32;
type DestroyContext = unsafe extern "C" fn(*mut c_void, *mut c_void) -> u32;
type Terminate = unsafe extern "C" fn(*mut c_void) -> u32;
type GetError = unsafe extern "C" fn() -> i32;
type GetProcAddress = unsafe extern "C" fn(*const c_char) -> *mut c_void;

/// The EGL entry points the renderer calls.
struct Egl {
    initialize: Initialize,
    choose_config: ChooseConfig,
    bind_api: BindApi,
    create_context: CreateContext,
    make_current: MakeCurrent,
    destroy_context: DestroyContext,
    terminate: Terminate,
    get_error: GetError,
    get_platform_display: GetPlatformDisplay,
}

fn render_error(message: impl Into<String>) -> Error {
    Error::Render(message.into())
}

/// The function `name` of the library `handle`, as the function-pointer type `F` that spells its
/// C signature.
fn function<F: Copy>(handle: *mut c_void, name: &str) -> Result<F> {
    assert_eq!(std::mem::size_of::<F>(), std::mem::size_of::<*mut c_void>());
    let c_name = CString::new(name).expect("EGL names hold no NUL");
    // SAFETY: a valid handle and a NUL-terminated symbol name.
    let found = unsafe { dlsym(handle, c_name.as_ptr()) };
    if found.is_null() {
        return Err(render_error(format!("the EGL library has no {name}")));
    }
    // SAFETY: `found` is the named EGL function and `F` its signature (a pointer-sized
    // function pointer, checked above).
    Ok(unsafe { std::mem::transmute_copy::<*mut c_void, F>(&found) })
}

/// `eglGetPlatformDisplayEXT`, an extension function EGL hands out through `eglGetProcAddress`.
fn platform_display(get_proc: GetProcAddress) -> Result<GetPlatformDisplay> {
    let name = CString::new("eglGetPlatformDisplayEXT").expect("no NUL");
    // SAFETY: eglGetProcAddress takes a NUL-terminated name and returns null when unknown.
    let found = unsafe { get_proc(name.as_ptr()) };
    if found.is_null() {
        return Err(render_error(
            "EGL has no eglGetPlatformDisplayEXT (Mesa's surfaceless platform is needed)",
        ));
    }
    // SAFETY: the extension's documented signature, a pointer-sized function pointer.
    Ok(unsafe { std::mem::transmute::<*mut c_void, GetPlatformDisplay>(found) })
}

impl Egl {
    /// Opens the EGL library `name` and looks up the entry points.
    fn open(name: &str) -> Result<Egl> {
        let c_name = CString::new(name)
            .map_err(|_| render_error(format!("the EGL library name {name:?} holds a NUL")))?;
        // SAFETY: a NUL-terminated name; dlopen returns null (and sets dlerror) on failure.
        let handle = unsafe { dlopen(c_name.as_ptr(), RTLD_NOW | RTLD_GLOBAL) };
        if handle.is_null() {
            // SAFETY: dlerror returns a NUL-terminated message after a failed dlopen.
            let reason = unsafe { std::ffi::CStr::from_ptr(dlerror()) }.to_string_lossy();
            return Err(render_error(format!(
                "no EGL library ({reason}); install libegl-dev and libgl1-mesa-dri"
            )));
        }
        Ok(Egl {
            initialize: function(handle, "eglInitialize")?,
            choose_config: function(handle, "eglChooseConfig")?,
            bind_api: function(handle, "eglBindAPI")?,
            create_context: function(handle, "eglCreateContext")?,
            make_current: function(handle, "eglMakeCurrent")?,
            destroy_context: function(handle, "eglDestroyContext")?,
            terminate: function(handle, "eglTerminate")?,
            get_error: function(handle, "eglGetError")?,
            get_platform_display: platform_display(function(handle, "eglGetProcAddress")?)?,
        })
    }

    fn failed(&self, call: &str) -> Error {
        // SAFETY: eglGetError takes no arguments and reads this thread's last EGL error.
        let code = unsafe { (self.get_error)() };
        render_error(format!("{call} failed (EGL error 0x{code:04x})"))
    }
}

/// An EGL context on Mesa's surfaceless platform, current on the thread that made it.
struct EglContext {
    egl: Egl,
    display: *mut c_void,
    context: *mut c_void,
}

impl EglContext {
    fn new(library: &str) -> Result<EglContext> {
        let egl = Egl::open(library)?;
        // SAFETY: the EGL calls below follow EGL 1.5: a display of the surfaceless platform
        // (no native display), initialised, a config for desktop OpenGL, a context made current
        // without surfaces (MuJoCo renders into its own framebuffer object). Every failure is
        // checked before the next call uses its result.
        unsafe {
            let display = (egl.get_platform_display)(
                EGL_PLATFORM_SURFACELESS_MESA,
                std::ptr::null_mut(),
                std::ptr::null(),
            );
            if display.is_null() {
                return Err(egl.failed("eglGetPlatformDisplayEXT(surfaceless)"));
            }
            let (mut major, mut minor) = (0, 0);
            if (egl.initialize)(display, &mut major, &mut minor) == 0 {
                return Err(egl.failed("eglInitialize"));
            }
            let attributes = [
                EGL_SURFACE_TYPE,
                EGL_PBUFFER_BIT,
                EGL_RENDERABLE_TYPE,
                EGL_OPENGL_BIT,
                EGL_RED_SIZE,
                8,
                EGL_GREEN_SIZE,
                8,
                EGL_BLUE_SIZE,
                8,
                EGL_DEPTH_SIZE,
                24,
                EGL_NONE,
            ];
            let (mut config, mut found) = (std::ptr::null_mut(), 0);
            if (egl.choose_config)(display, attributes.as_ptr(), &mut config, 1, &mut found) == 0
                || found < 1
            {
                let error = egl.failed("eglChooseConfig (8-bit RGB, 24-bit depth, OpenGL)");
                (egl.terminate)(display);
                return Err(error);
            }
            if (egl.bind_api)(EGL_OPENGL_API) == 0 {
                let error = egl.failed("eglBindAPI(OpenGL)");
                (egl.terminate)(display);
                return Err(error);
            }
            let context =
                (egl.create_context)(display, config, std::ptr::null_mut(), [EGL_NONE].as_ptr());
            if context.is_null() {
                let error = egl.failed("eglCreateContext");
                (egl.terminate)(display);
                return Err(error);
            }
            let none = std::ptr::null_mut();
            if (egl.make_current)(display, none, none, context) == 0 {
                let error = egl.failed("eglMakeCurrent");
                (egl.destroy_context)(display, context);
                (egl.terminate)(display);
                return Err(error);
            }
            Ok(EglContext {
                egl,
                display,
                context,
            })
        }
    }
}

impl Drop for EglContext {
    fn drop(&mut self) {
        let none = std::ptr::null_mut();
        // SAFETY: the display and context are the ones `new` made; releasing the current
        // context before destroying it, then the display connection.
        unsafe {
            (self.egl.make_current)(self.display, none, none, none);
            (self.egl.destroy_context)(self.display, self.context);
            (self.egl.terminate)(self.display);
        }
    }
}

/// The cameras of snakegait's clips and environments, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Camera {
    /// Follows the robot's centre of mass from behind and above (MuJoCo's tracking camera).
    Tracking,
    /// Straight down: in a clip fixed over the middle of its path, in an environment over the
    /// robot's centre of mass.
    Top,
    /// From the side: beside the middle of a clip's path, or beside the centre of mass.
    Side,
}

impl Camera {
    /// Every camera, as the command line names them.
    pub const ALL: [Camera; 3] = [Camera::Tracking, Camera::Top, Camera::Side];

    /// The camera's name (`tracking`, `top`, `side`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Camera::Tracking => "tracking",
            Camera::Top => "top",
            Camera::Side => "side",
        }
    }

    /// The camera called `name`.
    pub fn from_name(name: &str) -> Result<Camera> {
        Camera::ALL
            .into_iter()
            .find(|c| c.name() == name)
            .ok_or_else(|| crate::invalid!("camera", name, "must be one of tracking, top, side"))
    }
}

/// Where the camera looks from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum View {
    /// Follows a body (MuJoCo's tracking camera) from behind and above.
    Tracking {
        /// The body the camera follows (its id).
        body: usize,
    },
    /// Straight down from above, centred on `lookat` (world metres).
    Top {
        /// The point seen at the frame's centre.
        lookat: [f64; 3],
    },
    /// From the side (looking along +y), centred on `lookat`.
    Side {
        /// The point seen at the frame's centre.
        lookat: [f64; 3],
    },
}

/// A frame: `height` rows of `width` RGB pixels, top row first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frame {
    /// Pixels across.
    pub width: usize,
    /// Pixels down.
    pub height: usize,
    /// `width x height x 3` bytes, row-major from the top-left corner.
    pub rgb: Vec<u8>,
}

/// Largest frame side, pixels (MuJoCo's offscreen buffer is allocated at this size at most).
pub const MAX_SIDE: usize = 4096;

/// MuJoCo's renderer for one model, offscreen: scene, GL context and camera.
pub struct Renderer {
    // field order is drop order: MuJoCo's GL objects before the EGL context that holds them
    context: Box<ffi::mjrContext>,
    scene: Box<ffi::mjvScene>,
    option: ffi::mjvOption,
    model: Arc<Model>,
    _egl: EglContext,
    width: usize,
    height: usize,
    /// A renderer is bound to the thread whose EGL context is current.
    _thread_bound: PhantomData<*const ()>,
}

impl Renderer {
    /// A renderer of `model`'s scenes at `width x height` pixels through the EGL library that
    /// `SNAKEGAIT_EGL_LIBRARY` names (default `libEGL.so.1`); fails with [`Error::Render`] (one
    /// line) when the machine has no EGL or OpenGL.
    pub fn new(model: &Model, width: usize, height: usize) -> Result<Renderer> {
        let library = std::env::var(EGL_LIBRARY_VAR).unwrap_or_else(|_| "libEGL.so.1".into());
        Renderer::with_egl_library(model, width, height, &library)
    }

    /// [`Renderer::new`] through the EGL library `library` (a file name `dlopen` finds, or a
    /// path).
    pub fn with_egl_library(
        model: &Model,
        width: usize,
        height: usize,
        library: &str,
    ) -> Result<Renderer> {
        super::ensure_runtime()?;
        if !(1..=MAX_SIDE).contains(&width) || !(1..=MAX_SIDE).contains(&height) {
            return Err(crate::invalid!(
                "frame size",
                format!("{width} x {height}"),
                "each side must be in 1..={MAX_SIDE} pixels"
            ));
        }
        let egl = EglContext::new(library)?;
        // the offscreen buffer's size is the model's `visual/global/offwidth, offheight`: a copy
        // of the model carries the frame size (the physics is untouched)
        let sized = model.with_offscreen_size(width, height)?;
        let mut scene = Box::<ffi::mjvScene>::default();
        let mut context = Box::<ffi::mjrContext>::default();
        let mut option = ffi::mjvOption::default();
        let raw_model = sized.raw.as_ptr() as *const ffi::mjModel;
        // SAFETY: default-initialised structs are what MuJoCo's `mjv_default*` / `mjr_default*`
        // expect; the model outlives the scene and context (both owned by this renderer, dropped
        // first); the EGL context is current on this thread while the GL context is made.
        guarded("mjr_makeContext", || unsafe {
            ffi::mjv_defaultOption(&mut option);
            ffi::mjv_defaultScene(&mut *scene);
            ffi::mjv_makeScene(raw_model, &mut *scene, 2000);
            ffi::mjr_defaultContext(&mut *context);
            ffi::mjr_makeContext(raw_model, &mut *context, ffi::mjFONTSCALE_100 as c_int);
            ffi::mjr_setBuffer(ffi::mjFB_OFFSCREEN as c_int, &mut *context);
        })?;
        if context.currentBuffer != ffi::mjFB_OFFSCREEN as c_int
            || (context.offWidth as usize) < width
            || (context.offHeight as usize) < height
        {
            return Err(render_error(format!(
                "MuJoCo's offscreen buffer is {} x {}, not {width} x {height}",
                context.offWidth, context.offHeight
            )));
        }
        Ok(Renderer {
            context,
            scene,
            option,
            model: sized,
            _egl: egl,
            width,
            height,
            _thread_bound: PhantomData,
        })
    }

    /// Renders `data`'s current state (positions as of its last `forward`, `step` or
    /// `kinematics`) from `view`.
    ///
    /// # Errors
    /// A `data` of another model (a different number of bodies), or a MuJoCo error.
    pub fn render(&mut self, data: &Data, view: View) -> Result<Frame> {
        let raw_model = self.model.raw.as_ptr() as *const ffi::mjModel;
        if data.model.nbody() != self.model.nbody() {
            return Err(render_error(format!(
                "the data's model has {} bodies, the renderer's {}",
                data.model.nbody(),
                self.model.nbody()
            )));
        }
        let mut camera = ffi::mjvCamera::default();
        // SAFETY: a default camera, then plain field writes.
        unsafe { ffi::mjv_defaultCamera(&mut camera) };
        // (camera type, tracked body, look-at point, distance m, azimuth deg, elevation deg)
        let (kind, body, lookat, distance, azimuth, elevation) = match view {
            View::Tracking { body } => (ffi::mjCAMERA_TRACKING, body, [0.0; 3], 1.2, 135.0, -25.0),
            View::Top { lookat } => (ffi::mjCAMERA_FREE, 0, lookat, 1.5, 90.0, -89.9),
            View::Side { lookat } => (ffi::mjCAMERA_FREE, 0, lookat, 1.2, 90.0, 0.0),
        };
        camera.type_ = kind as c_int;
        if kind == ffi::mjCAMERA_TRACKING {
            camera.trackbodyid = body as c_int;
            // MuJoCo's tracking camera moves its look-at point only part of the way to the body
            // each update (it smooths a viewer's camera); a frame's camera is new, so it starts
            // at the body's subtree centre of mass, where the update leaves it
            camera.lookat = data.subtree_com().get(body).copied().unwrap_or_default();
        } else {
            camera.lookat = lookat;
        }
        camera.distance = distance;
        camera.azimuth = azimuth;
        camera.elevation = elevation;
        let viewport = ffi::mjrRect {
            left: 0,
            bottom: 0,
            width: self.width as c_int,
            height: self.height as c_int,
        };
        let mut rgb = vec![0u8; self.width * self.height * 3];
        let (scene, context) = (&mut *self.scene, &mut *self.context);
        let option = &self.option;
        let data_raw = data.raw.as_ptr();
        // SAFETY: the scene and context were made for this model's copy (same structure as the
        // data's model, checked above); the EGL context is current on this thread (a renderer
        // cannot leave it); `rgb` holds the viewport's `width x height x 3` bytes.
        guarded("mjr_render", || unsafe {
            ffi::mjv_updateScene(
                raw_model,
                data_raw,
                option,
                std::ptr::null(),
                &mut camera,
                ffi::mjCAT_ALL as c_int,
                scene,
            );
            add_floor_grid(scene, camera.lookat);
            ffi::mjr_render(viewport, scene, context);
            ffi::mjr_readPixels(rgb.as_mut_ptr(), std::ptr::null_mut(), viewport, context);
        })?;
        // OpenGL's rows run bottom-up
        let row = self.width * 3;
        let mut flipped = Vec::with_capacity(rgb.len());
        for line in rgb.chunks_exact(row).rev() {
            flipped.extend_from_slice(line);
        }
        Ok(Frame {
            width: self.width,
            height: self.height,
            rgb: flipped,
        })
    }
}

/// Spacing of the floor grid's lines, metres.
pub const GRID_SPACING_M: f64 = 0.1;
/// Half the width of a grid line, metres: 7 mm lines stay at least a pixel wide in a 320-pixel
/// top view of 1.2 m (thinner ones broke up without multisampling).
const GRID_HALF_WIDTH_M: f64 = 0.0035;
/// Lines of the grid on each side of its centre (a 6 m square).
const GRID_HALF_LINES: i32 = 30;

/// Adds a grid of thin dark lines on the floor, centred on the grid point nearest `lookat`, as
/// decoration geoms of the scene: the model's floor is one flat colour, against which a gait's
/// travel is invisible. The grid is fixed in the world (a tracking camera moves over it) and
/// lies 1.5 mm above the floor plane, below every link (the links rest 3 cm up), so it never
/// hides the robot. Lines beyond the scene's free geoms are left out.
///
/// # Safety
/// `scene` is a scene made by `mjv_makeScene` and updated by `mjv_updateScene`.
unsafe fn add_floor_grid(scene: &mut ffi::mjvScene, lookat: [f64; 3]) {
    let extent_m = f64::from(GRID_HALF_LINES) * GRID_SPACING_M;
    let centre = lookat.map(|v| (v / GRID_SPACING_M).round() * GRID_SPACING_M);
    let rgba = [0.45f32, 0.45, 0.5, 1.0];
    let identity = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    for line in -GRID_HALF_LINES..=GRID_HALF_LINES {
        let offset_m = f64::from(line) * GRID_SPACING_M;
        // (half sizes, centre) of a line along x, then of one along y
        let along_x = (
            [extent_m, GRID_HALF_WIDTH_M, 0.0005],
            [centre[0], centre[1] + offset_m, 0.001],
        );
        let along_y = (
            [GRID_HALF_WIDTH_M, extent_m, 0.0005],
            [centre[0] + offset_m, centre[1], 0.001],
        );
        for (size, pos) in [along_x, along_y] {
            if scene.ngeom >= scene.maxgeom {
                return;
            }
            // SAFETY (the caller's): `geoms` holds `maxgeom` entries and `ngeom` is below it.
            let geom = unsafe { &mut *scene.geoms.add(scene.ngeom as usize) };
            // SAFETY: a geom slot of the scene and arrays of the lengths MuJoCo reads (3, 3, 9, 4).
            unsafe {
                ffi::mjv_initGeom(
                    geom,
                    ffi::mjGEOM_BOX as c_int,
                    size.as_ptr(),
                    pos.as_ptr(),
                    identity.as_ptr(),
                    rgba.as_ptr(),
                )
            };
            geom.category = ffi::mjCAT_DECOR as c_int;
            scene.ngeom += 1;
        }
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        // SAFETY: the context and scene were made by `new` and are freed once, while the EGL
        // context that owns the GL objects is still current (it is dropped after).
        unsafe {
            ffi::mjr_freeContext(&mut *self.context);
            ffi::mjv_freeScene(&mut *self.scene);
        }
    }
}
