//! Undo and redo of the parameters.

use super::Params;

/// Undo and redo of parameter changes.
#[derive(Clone, Debug, Default)]
pub struct History {
    undo: Vec<Params>,
    redo: Vec<Params>,
}

impl History {
    /// Records `before` as the state to return to; clears the redo stack.
    pub fn record(&mut self, before: Params) {
        if self.undo.last() != Some(&before) {
            self.undo.push(before);
        }
        self.redo.clear();
    }

    /// The state before `current`, if any (`current` goes onto the redo stack).
    pub fn undo(&mut self, current: Params) -> Option<Params> {
        let p = self.undo.pop()?;
        self.redo.push(current);
        Some(p)
    }

    /// The state undone last, if any (`current` goes onto the undo stack).
    pub fn redo(&mut self, current: Params) -> Option<Params> {
        let p = self.redo.pop()?;
        self.undo.push(current);
        Some(p)
    }

    /// Whether there is something to undo.
    #[must_use]
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    /// Whether there is something to redo.
    #[must_use]
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
}
