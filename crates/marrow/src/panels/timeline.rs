//! The timeline: play and pause, the frame steps, the scrub bar with the time, the speed,
//! the clip, and what the 3D view draws of the motion.

use super::{Request, Rooms};
use crate::commands::Command;
use crate::playback::{Show, FRAME};

/// Lays out the timeline bar.
pub fn show(ui: &mut egui::Ui, r: &mut Rooms) {
    let doc = r.doc;
    ui.horizontal(|ui| {
        let pb = &mut *r.playback;
        let button = |ui: &mut egui::Ui, label: &str, c: Command| {
            let tip = format!("{} ({})", c.help(), c.shortcut_text(ui.ctx()));
            ui.button(label).on_hover_text(tip).clicked()
        };
        if button(ui, "|<", Command::Restart) {
            r.requests.push(Request::Run(Command::Restart));
        }
        if button(ui, "<", Command::StepBack) {
            r.requests.push(Request::Run(Command::StepBack));
        }
        let play = if pb.playing { "Pause" } else { "Play" };
        if button(ui, play, Command::PlayPause) {
            r.requests.push(Request::Run(Command::PlayPause));
        }
        if button(ui, ">", Command::StepForward) {
            r.requests.push(Request::Run(Command::StepForward));
        }
        let duration = pb.duration(doc);
        let mut t = pb.clip_time(doc);
        let end = duration.unwrap_or(10.0).max(FRAME);
        let frames = (t / FRAME).round() as u64;
        let time = ui.label(match duration {
            Some(d) => format!("{t:5.2} / {d:.2} s  frame {frames:3}"),
            None => format!("{t:5.2} s  frame {frames:3}  (no clip)"),
        });
        ui.spacing_mut().slider_width = (ui.available_width() - 16.0).max(60.0);
        let scrub = ui
            .add(egui::Slider::new(&mut t, 0.0..=end).show_value(false))
            .labelled_by(time.id)
            .on_hover_text(
                "Scrub: the motion restarts at the time you let go, from the skinning pose at rest",
            );
        if scrub.drag_stopped() || (scrub.changed() && !scrub.dragged()) {
            r.requests.push(Request::Seek(t));
        }
    });
    ui.horizontal(|ui| {
        let pb = &mut *r.playback;
        egui::ComboBox::from_label("speed")
            .selected_text(format!("{}x", pb.speed))
            .width(56.0)
            .show_ui(ui, |ui| {
                for s in [0.1, 0.25, 0.5, 1.0, 2.0] {
                    ui.selectable_value(&mut pb.speed, s, format!("{s}x"));
                }
            })
            .response
            .on_hover_text("Playback speed (the simulation's time step stays 1/60 s)");
        if let Some(rig) = &doc.rig {
            let name = |i: usize| {
                let n = &rig.clips[i].name;
                if n.is_empty() {
                    format!("clip {i}")
                } else {
                    n.clone()
                }
            };
            let current = pb.clip.map_or("rest pose".to_string(), name);
            let mut chosen = pb.clip;
            egui::ComboBox::from_label("clip")
                .selected_text(current)
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut chosen, None, "rest pose");
                    for i in 0..rig.clips.len() {
                        ui.selectable_value(&mut chosen, Some(i), name(i));
                    }
                })
                .response
                .on_hover_text("The clip the skeleton plays");
            if chosen != pb.clip {
                r.requests.push(Request::SetClip(chosen));
            }
        }
        let before = pb.show;
        egui::ComboBox::from_label("show")
            .selected_text(match pb.show {
                Show::Simulated => "simulated",
                Show::Skinned => "skinning only",
                Show::Both => "simulated + ghost",
                Show::Motion => "secondary motion",
            })
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut pb.show, Show::Simulated, "simulated");
                ui.selectable_value(&mut pb.show, Show::Skinned, "skinning only");
                ui.selectable_value(&mut pb.show, Show::Both, "simulated + ghost");
                ui.selectable_value(&mut pb.show, Show::Motion, "secondary motion");
            })
            .response
            .on_hover_text(
                "What the 3D view draws: the simulated skin, the skinning-only pose, the \
                 simulated skin with the skinning-only pose as a ghost wireframe, or the \
                 simulated skin coloured by its secondary motion (the distance from the \
                 skinning-only pose, 0 to 2% of the character's size through the colormap)",
            );
        if pb.show != before {
            pb.generation += 1;
        }
        ui.checkbox(&mut r.tools.grab, "grab")
            .on_hover_text(format!(
                "{} ({})",
                Command::GrabTool.help(),
                Command::GrabTool.shortcut_text(ui.ctx())
            ));
        if let Some((_, job)) = &r.jobs.motion {
            ui.spinner();
            ui.label(format!(
                "exporting motion: {} ({:.0} s)",
                job.step(),
                job.seconds()
            ));
            // the simulation stops between frames; once the file is being written, it ends
            if job.is_cancelled() {
                ui.label("cancelling");
            } else if job.step() != crate::playback::WRITING
                && ui
                    .button("Cancel")
                    .on_hover_text("Stop the export; nothing is written")
                    .clicked()
            {
                r.requests.push(Request::CancelMotion);
            }
        } else if let Some(note) = &r.state.motion_note {
            ui.label(note);
        }
        if let Some(e) = &pb.error {
            ui.colored_label(egui::Color32::from_rgb(230, 110, 90), e);
        }
    });
}
