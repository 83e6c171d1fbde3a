//! The sphere view: the original and compressed lobes (the wgpu sphere widget), the incoming
//! direction of a BRDF, and picking a direction.

use glam::DVec3;

use crate::gui::app::Command;
use crate::gui::model::{Kind, Outcome, Packed};
use crate::gui::sphere::SphereView;

/// The sphere view around its widget.
pub struct SphereTab {
    /// The widget (the app sets its data when the outcome changes).
    pub view: SphereView,
}

impl SphereTab {
    /// Draws the lobes of outcome `o` (a `kind` quantity), with the incoming direction
    /// `incoming` for a BRDF.
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        o: &Outcome,
        kind: Kind,
        incoming: DVec3,
    ) -> Vec<Command> {
        let mut cmds = Vec::new();
        if o.lobe_compressed.is_none() {
            ui.label(if matches!(o.packed, Packed::PhaseMu(_)) {
                "A μ-only phase function (an isotropic medium's) depends on the scattering angle \
                 alone: see its curves in the Spectrum view."
            } else {
                "A spectrum has no directions: see the Spectrum and Teaching views."
            });
            return cmds;
        }
        if kind.has_incoming() {
            let inc = incoming;
            let (mut theta, mut phi) = (
                inc.z.clamp(-1.0, 1.0).acos().to_degrees(),
                inc.y.atan2(inc.x).to_degrees(),
            );
            ui.horizontal(|ui| {
                ui.label("incoming direction");
                let a = ui
                    .add(egui::Slider::new(&mut theta, 0.0..=89.0).text("θi (deg)"))
                    .on_hover_text("Polar angle of the incoming direction (or drag the yellow handle on the sphere)");
                let b = ui
                    .add(egui::Slider::new(&mut phi, -180.0..=180.0).text("φi (deg)"))
                    .on_hover_text("Azimuth of the incoming direction");
                if a.changed() || b.changed() {
                    let (t, f) = (theta.to_radians(), phi.to_radians());
                    cmds.push(Command::SetIncoming(DVec3::new(
                        t.sin() * f.cos(),
                        t.sin() * f.sin(),
                        t.cos(),
                    )));
                }
            });
        }
        let r = self.view.ui(ui);
        if let Some(d) = r.incoming_changed {
            cmds.push(Command::SetIncoming(d));
        }
        if let Some(d) = r.picked {
            cmds.push(Command::Pick(d));
        }
        cmds
    }
}
