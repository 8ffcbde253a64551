//! The application's commands: what the menus, the keyboard and the F1 help all read, so a
//! shortcut is written once. The gestures of the views (dragging, the wheel) are listed here
//! too, for the help.

use egui::{Key, KeyboardShortcut, Modifiers};

/// Something the user can ask for from a menu or the keyboard.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// File > Open.
    Open,
    /// File > Save (asks for a name the first time).
    Save,
    /// File > Save as.
    SaveAs,
    /// File > Import map.
    ImportMap,
    /// File > Export map.
    ExportMap,
    /// File > Export lattice.
    ExportLattice,
    /// File > Export motion.
    ExportMotion,
    /// Edit > Undo.
    Undo,
    /// Edit > Redo.
    Redo,
    /// Frame the whole character.
    FrameAll,
    /// A larger brush.
    GrowBrush,
    /// A smaller brush.
    ShrinkBrush,
    /// The map value under the pointer into the brush value.
    SampleValue,
    /// The shortcut list.
    ToggleHelp,
    /// Play or pause the timeline.
    PlayPause,
    /// One frame forward.
    StepForward,
    /// One frame back.
    StepBack,
    /// Back to the start of the timeline, at rest.
    Restart,
    /// The grab tool on or off.
    GrabTool,
}

const fn key(modifiers: Modifiers, k: Key) -> KeyboardShortcut {
    KeyboardShortcut::new(modifiers, k)
}

const CMD_SHIFT: Modifiers = Modifiers {
    alt: false,
    ctrl: false,
    shift: true,
    mac_cmd: false,
    command: true,
};

impl Command {
    /// Every command, in the order the help lists them.
    pub const ALL: [Command; 19] = [
        Command::Open,
        Command::Save,
        Command::SaveAs,
        Command::ImportMap,
        Command::ExportMap,
        Command::ExportLattice,
        Command::ExportMotion,
        Command::Undo,
        Command::Redo,
        Command::FrameAll,
        Command::GrowBrush,
        Command::ShrinkBrush,
        Command::SampleValue,
        Command::PlayPause,
        Command::StepForward,
        Command::StepBack,
        Command::Restart,
        Command::GrabTool,
        Command::ToggleHelp,
    ];

    /// The menu's label.
    pub fn label(self) -> &'static str {
        match self {
            Command::Open => "Open...",
            Command::Save => "Save",
            Command::SaveAs => "Save as...",
            Command::ImportMap => "Import map...",
            Command::ExportMap => "Export map...",
            Command::ExportLattice => "Export lattice...",
            Command::ExportMotion => "Export motion...",
            Command::Undo => "Undo",
            Command::Redo => "Redo",
            Command::FrameAll => "Frame all",
            Command::GrowBrush => "Larger brush",
            Command::ShrinkBrush => "Smaller brush",
            Command::SampleValue => "Sample value",
            Command::ToggleHelp => "Shortcuts",
            Command::PlayPause => "Play / pause",
            Command::StepForward => "Next frame",
            Command::StepBack => "Previous frame",
            Command::Restart => "Back to start",
            Command::GrabTool => "Grab tool",
        }
    }

    /// What it does (the menu's tooltip and the help's line).
    pub fn help(self) -> &'static str {
        match self {
            Command::Open => "Open a project (.marrow) or a mesh (.glb, .gltf, .obj).",
            Command::Save => "Save the project (painted maps, channels, settings, mesh).",
            Command::SaveAs => "Save the project under a new name.",
            Command::ImportMap => {
                "Replace this channel's map with an image (PNG or EXR; the first channel is \
                 the value)."
            }
            Command::ExportMap => "Write this channel's map as a 16-bit grey PNG.",
            Command::ExportLattice => {
                "Write the lattice as .json, .mlat, .vti, .vtu, .vdb or .npz, as marrow bake does."
            }
            Command::ExportMotion => {
                "Simulate the clip once through (2 s without one) at 60 frames a second with \
                 the simulation panel's settings, solved to 1e-6 as marrow simulate does, and \
                 write the skin's motion (.npz, .pc2 or .glb), on a thread."
            }
            Command::Undo => "Take back the last stroke or settings change.",
            Command::Redo => "Bring back what undo took back.",
            Command::FrameAll => "Frame the whole character in the 3D view.",
            Command::GrowBrush => "Make the brush 15% larger.",
            Command::ShrinkBrush => "Make the brush 15% smaller.",
            Command::SampleValue => "Sample the map under the pointer into the brush value.",
            Command::ToggleHelp => "The list of mouse and keyboard shortcuts.",
            Command::PlayPause => {
                "Play the clip with the simulation (the secondary motion of the painted \
                 stiffness), or pause it. Painting while it plays reaches the simulation at once."
            }
            Command::StepForward => "Simulate one frame (1/60 s) and pause.",
            Command::StepBack => {
                "One frame back: the motion restarts there from the skinning pose, at rest."
            }
            Command::Restart => "Back to the start of the clip, the body at rest.",
            Command::GrabTool => {
                "Grab instead of paint: left drag pulls the skin, the body follows softly, \
                 playing or paused, and wobbles back when let go. G again to paint."
            }
        }
    }

    /// Its keyboard shortcuts, the first the one menus show.
    pub fn shortcuts(self) -> &'static [KeyboardShortcut] {
        const OPEN: [KeyboardShortcut; 1] = [key(Modifiers::COMMAND, Key::O)];
        const SAVE: [KeyboardShortcut; 1] = [key(Modifiers::COMMAND, Key::S)];
        const SAVE_AS: [KeyboardShortcut; 1] = [key(CMD_SHIFT, Key::S)];
        const UNDO: [KeyboardShortcut; 1] = [key(Modifiers::COMMAND, Key::Z)];
        const REDO: [KeyboardShortcut; 2] =
            [key(CMD_SHIFT, Key::Z), key(Modifiers::COMMAND, Key::Y)];
        const FRAME: [KeyboardShortcut; 1] = [key(Modifiers::NONE, Key::Period)];
        const PLAY: [KeyboardShortcut; 1] = [key(Modifiers::NONE, Key::Space)];
        const NEXT: [KeyboardShortcut; 1] = [key(Modifiers::NONE, Key::ArrowRight)];
        const PREVIOUS: [KeyboardShortcut; 1] = [key(Modifiers::NONE, Key::ArrowLeft)];
        const START: [KeyboardShortcut; 1] = [key(Modifiers::NONE, Key::Home)];
        const GRAB: [KeyboardShortcut; 1] = [key(Modifiers::NONE, Key::G)];
        const GROW: [KeyboardShortcut; 1] = [key(Modifiers::NONE, Key::CloseBracket)];
        const SHRINK: [KeyboardShortcut; 1] = [key(Modifiers::NONE, Key::OpenBracket)];
        const SAMPLE: [KeyboardShortcut; 1] = [key(Modifiers::NONE, Key::S)];
        const HELP: [KeyboardShortcut; 1] = [key(Modifiers::NONE, Key::F1)];
        match self {
            Command::Open => &OPEN,
            Command::Save => &SAVE,
            Command::SaveAs => &SAVE_AS,
            Command::Undo => &UNDO,
            Command::Redo => &REDO,
            Command::FrameAll => &FRAME,
            Command::GrowBrush => &GROW,
            Command::ShrinkBrush => &SHRINK,
            Command::SampleValue => &SAMPLE,
            Command::ToggleHelp => &HELP,
            Command::PlayPause => &PLAY,
            Command::StepForward => &NEXT,
            Command::StepBack => &PREVIOUS,
            Command::Restart => &START,
            Command::GrabTool => &GRAB,
            Command::ImportMap
            | Command::ExportMap
            | Command::ExportLattice
            | Command::ExportMotion => &[],
        }
    }

    /// Whether its shortcut works while a text field has the keyboard (file commands do;
    /// the others' keys belong to the field, its own undo included).
    pub fn in_text_fields(self) -> bool {
        matches!(self, Command::Open | Command::Save | Command::SaveAs)
    }

    /// The shortcuts as the menus and the help write them ("Ctrl+Shift+Z or Ctrl+Y").
    pub fn shortcut_text(self, ctx: &egui::Context) -> String {
        let mac = ctx.os().is_mac();
        self.shortcuts()
            .iter()
            .map(|s| {
                // the key as printed on it ("]", "."), after the modifiers' names
                let names = egui::ModifierNames::NAMES;
                let mut mods = names.format(&s.modifiers, mac);
                if !mods.is_empty() {
                    mods += names.concat;
                }
                // the arrows by name: their symbols are not in egui's fonts
                let k = s.logical_key;
                let key = match k {
                    Key::ArrowLeft | Key::ArrowRight | Key::ArrowUp | Key::ArrowDown => k.name(),
                    _ => k.symbol_or_name(),
                };
                mods + key
            })
            .collect::<Vec<_>>()
            .join(" or ")
    }

    /// Whether one of its shortcuts was pressed this frame (modifiers exactly as written:
    /// Ctrl+Shift+Z is redo, never undo too).
    pub fn pressed(self, input: &egui::InputState) -> bool {
        self.shortcuts()
            .iter()
            .any(|s| input.modifiers.matches_exact(s.modifiers) && input.key_pressed(s.logical_key))
    }

    /// The commands whose shortcut was pressed this frame.
    pub fn pressed_now(ctx: &egui::Context) -> Vec<Command> {
        let text = ctx.egui_wants_keyboard_input();
        ctx.input(|i| {
            Command::ALL
                .into_iter()
                .filter(|c| (!text || c.in_text_fields()) && c.pressed(i))
                .collect()
        })
    }
}

/// The views' mouse gestures and held keys, for the help (they are not commands: they act
/// where the pointer is).
pub const GESTURES: [(&str, &str); 10] = [
    ("Left drag", "paint on the skin"),
    ("Middle drag / Alt + left drag", "orbit"),
    ("Shift + middle drag", "pan"),
    ("Wheel", "zoom"),
    ("Shift + left drag", "smooth"),
    (
        "Ctrl + left drag",
        "invert: subtract for add, erase for set",
    ),
    ("Wheel / middle drag on the map", "zoom / pan the map view"),
    ("F + mouse motion", "brush radius (as Blender's F)"),
    ("Left click in a slice", "move the other two slices there"),
    (
        "Drag the timeline",
        "scrub: the motion restarts where you let go (the cut face and the slices show the rest lattice)",
    ),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_two_commands_share_a_shortcut() {
        let all: Vec<(Command, KeyboardShortcut)> = Command::ALL
            .iter()
            .flat_map(|c| c.shortcuts().iter().map(move |s| (*c, *s)))
            .collect();
        for (i, (a, s)) in all.iter().enumerate() {
            for (b, t) in &all[i + 1..] {
                assert!(s != t, "{a:?} and {b:?} share {s:?}");
            }
        }
    }

    #[test]
    fn ctrl_shift_z_is_redo_only() {
        let mut input = egui::InputState::default();
        input.modifiers = Modifiers::COMMAND | Modifiers::SHIFT | Modifiers::CTRL;
        input.keys_down.insert(Key::Z);
        // key_pressed reads this frame's events
        input.events.push(egui::Event::Key {
            key: Key::Z,
            physical_key: None,
            pressed: true,
            repeat: false,
            modifiers: input.modifiers,
        });
        assert!(Command::Redo.pressed(&input));
        assert!(!Command::Undo.pressed(&input));
    }
}
