//! The 3D sphere view (wgpu): lobes, colour-mapped spheres, subdivision wireframe, the incoming
//! direction gizmo, and the 2D polar plot. Scaffold: filled in by issue 7.
