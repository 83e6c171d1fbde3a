//! The wgpu side of the sphere view. Each view slot renders into its own offscreen colour
//! (4× MSAA where the adapter allows) and depth target inside an `egui_wgpu` paint
//! callback's `prepare`, so the 3D pass has its own depth buffer whatever egui's render pass
//! is configured with; the resolved texture is registered with egui's renderer as a native
//! texture and shown as an image in the same frame.

use std::sync::Arc;

use eframe::egui_wgpu::{self, wgpu};
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

use super::mesh::{VERTEX_BYTES, Vertex, vertex_bytes};

const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Pipelines shared by the slots.
struct Pipelines {
    mesh: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
    uniform_layout: wgpu::BindGroupLayout,
    samples: u32,
}

/// The render targets of one slot at one size.
struct Target {
    size: [u32; 2],
    msaa: Option<wgpu::TextureView>,
    resolve: wgpu::TextureView,
    depth: wgpu::TextureView,
}

/// Vertex buffers of one slot's surface (triangles and wireframe), made from geometry of
/// generation `generation`.
struct SurfaceBuffers {
    generation: u64,
    tris: Option<(wgpu::Buffer, u32)>,
    lines: Option<(wgpu::Buffer, u32)>,
}

struct Slot {
    target: Target,
    texture: egui::TextureId,
    uniform: wgpu::Buffer,
    bind: wgpu::BindGroup,
    surface: Option<SurfaceBuffers>,
}

/// The GPU state of one [`super::SphereView`]: pipelines and up to two view slots.
pub(super) struct Gpu {
    state: egui_wgpu::RenderState,
    pipelines: Arc<Pipelines>,
    slots: Vec<Option<Slot>>,
}

/// What one view draws this frame.
pub(super) struct Frame<'a> {
    /// Size of the view in physical pixels.
    pub size_px: [u32; 2],
    /// The geometry's generation: buffers are rebuilt only when it changes.
    pub generation: u64,
    /// Builds the surface geometry (called only when `generation` is new).
    pub surface: &'a dyn Fn() -> super::mesh::Geometry,
    /// Lines rebuilt every frame (axes, gizmo).
    pub overlay: &'a [Vertex],
    /// Camera.
    pub clip_from_world: Mat4,
    /// Eye position.
    pub eye: Vec3,
}

fn buffer(device: &wgpu::Device, v: &[Vertex], label: &str) -> Option<(wgpu::Buffer, u32)> {
    (!v.is_empty()).then(|| {
        (
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: &vertex_bytes(v),
                usage: wgpu::BufferUsages::VERTEX,
            }),
            v.len() as u32,
        )
    })
}

impl Gpu {
    /// Creates the pipelines on `state`'s device.
    pub fn new(state: &egui_wgpu::RenderState) -> Gpu {
        let device = &state.device;
        let feats = state.adapter.get_texture_format_features(COLOUR_FORMAT);
        let dfeats = state.adapter.get_texture_format_features(DEPTH_FORMAT);
        let samples =
            if feats.flags.sample_count_supported(4) && dfeats.flags.sample_count_supported(4) {
                4
            } else {
                1
            };
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("sphere view shaders"),
            source: wgpu::ShaderSource::Wgsl(include_str!("sphere.wgsl").into()),
        });
        let uniform_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sphere view uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: wgpu::BufferSize::new(80),
                },
                count: None,
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sphere view layout"),
            bind_group_layouts: &[Some(&uniform_layout)],
            immediate_size: 0,
        });
        let pipeline = |topology, fs: &str, label: &str| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: VERTEX_BYTES,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &wgpu::vertex_attr_array![
                            0 => Float32x3, 1 => Float32x3, 2 => Float32x4
                        ],
                    })],
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: wgpu::StencilState::default(),
                    bias: wgpu::DepthBiasState::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: samples,
                    mask: !0,
                    alpha_to_coverage_enabled: false,
                },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOUR_FORMAT,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let mesh = pipeline(
            wgpu::PrimitiveTopology::TriangleList,
            "fs_mesh",
            "sphere mesh",
        );
        let lines = pipeline(wgpu::PrimitiveTopology::LineList, "fs_line", "sphere lines");
        Gpu {
            state: state.clone(),
            pipelines: Arc::new(Pipelines {
                mesh,
                lines,
                uniform_layout,
                samples,
            }),
            slots: Vec::new(),
        }
    }

    fn target(&self, size: [u32; 2]) -> Target {
        let device = &self.state.device;
        let extent = wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: 1,
        };
        let tex = |samples: u32, format, usage, label: &str| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: extent,
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
                .create_view(&wgpu::TextureViewDescriptor::default())
        };
        let s = self.pipelines.samples;
        let attach = wgpu::TextureUsages::RENDER_ATTACHMENT;
        Target {
            size,
            msaa: (s > 1).then(|| tex(s, COLOUR_FORMAT, attach, "sphere view msaa")),
            resolve: tex(
                1,
                COLOUR_FORMAT,
                attach | wgpu::TextureUsages::TEXTURE_BINDING,
                "sphere view colour",
            ),
            depth: tex(s, DEPTH_FORMAT, attach, "sphere view depth"),
        }
    }

    /// Prepares slot `slot` for `frame` and returns the egui texture that will hold its image
    /// and the paint callback that renders it (add the callback to the painter before the
    /// image that shows the texture).
    pub fn frame(&mut self, slot: usize, frame: &Frame<'_>) -> (egui::TextureId, ViewCallback) {
        let size = [frame.size_px[0].max(1), frame.size_px[1].max(1)];
        if self.slots.len() <= slot {
            self.slots.resize_with(slot + 1, || None);
        }
        // Targets: (re)made when the size changes; the egui texture id is kept.
        let needs_target = self.slots[slot]
            .as_ref()
            .is_none_or(|s| s.target.size != size);
        if needs_target {
            let target = self.target(size);
            let mut renderer = self.state.renderer.write();
            match &mut self.slots[slot] {
                Some(s) => {
                    renderer.update_egui_texture_from_wgpu_texture(
                        &self.state.device,
                        &target.resolve,
                        wgpu::FilterMode::Nearest,
                        s.texture,
                    );
                    s.target = target;
                }
                None => {
                    let texture = renderer.register_native_texture(
                        &self.state.device,
                        &target.resolve,
                        wgpu::FilterMode::Nearest,
                    );
                    let uniform = self.state.device.create_buffer(&wgpu::BufferDescriptor {
                        label: Some("sphere view uniforms"),
                        size: 80,
                        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                        mapped_at_creation: false,
                    });
                    let bind = self
                        .state
                        .device
                        .create_bind_group(&wgpu::BindGroupDescriptor {
                            label: Some("sphere view uniforms"),
                            layout: &self.pipelines.uniform_layout,
                            entries: &[wgpu::BindGroupEntry {
                                binding: 0,
                                resource: uniform.as_entire_binding(),
                            }],
                        });
                    self.slots[slot] = Some(Slot {
                        target,
                        texture,
                        uniform,
                        bind,
                        surface: None,
                    });
                }
            }
        }
        let device = &self.state.device;
        let s = self.slots[slot].as_mut().expect("slot made above");
        // Surface buffers: rebuilt when the geometry's generation changes.
        if s.surface.as_ref().map(|b| b.generation) != Some(frame.generation) {
            let g = (frame.surface)();
            s.surface = Some(SurfaceBuffers {
                generation: frame.generation,
                tris: buffer(device, &g.tris, "sphere surface"),
                lines: buffer(device, &g.lines, "sphere wireframe"),
            });
        }
        let mut u = Vec::with_capacity(80);
        for f in frame.clip_from_world.to_cols_array() {
            u.extend_from_slice(&f.to_ne_bytes());
        }
        for f in frame.eye.extend(1.0).to_array() {
            u.extend_from_slice(&f.to_ne_bytes());
        }
        self.state.queue.write_buffer(&s.uniform, 0, &u);
        let surface = s.surface.as_ref().expect("made above");
        let cb = ViewCallback {
            pipelines: self.pipelines.clone(),
            colour: s
                .target
                .msaa
                .clone()
                .unwrap_or_else(|| s.target.resolve.clone()),
            resolve: s.target.msaa.is_some().then(|| s.target.resolve.clone()),
            depth: s.target.depth.clone(),
            bind: s.bind.clone(),
            tris: surface.tris.clone(),
            lines: surface.lines.clone(),
            overlay: buffer(device, frame.overlay, "sphere overlay"),
        };
        (s.texture, cb)
    }
}

impl Drop for Gpu {
    fn drop(&mut self) {
        let mut renderer = self.state.renderer.write();
        for s in self.slots.iter().flatten() {
            renderer.free_texture(&s.texture);
        }
    }
}

/// The paint callback of one view: renders the 3D pass into the slot's offscreen target in
/// `prepare` (egui draws the resolved texture as an image afterwards).
pub(super) struct ViewCallback {
    pipelines: Arc<Pipelines>,
    colour: wgpu::TextureView,
    resolve: Option<wgpu::TextureView>,
    depth: wgpu::TextureView,
    bind: wgpu::BindGroup,
    tris: Option<(wgpu::Buffer, u32)>,
    lines: Option<(wgpu::Buffer, u32)>,
    overlay: Option<(wgpu::Buffer, u32)>,
}

impl egui_wgpu::CallbackTrait for ViewCallback {
    fn prepare(
        &self,
        _device: &wgpu::Device,
        _queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        _resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("sphere view"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &self.colour,
                depth_slice: None,
                resolve_target: self.resolve.as_ref(),
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &self.bind, &[]);
        if let Some((b, n)) = &self.tris {
            pass.set_pipeline(&self.pipelines.mesh);
            pass.set_vertex_buffer(0, b.slice(..));
            pass.draw(0..*n, 0..1);
        }
        pass.set_pipeline(&self.pipelines.lines);
        for (b, n) in self.lines.iter().chain(&self.overlay) {
            pass.set_vertex_buffer(0, b.slice(..));
            pass.draw(0..*n, 0..1);
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        _render_pass: &mut wgpu::RenderPass<'static>,
        _resources: &egui_wgpu::CallbackResources,
    ) {
    }
}
