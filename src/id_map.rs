//! From particle ids to slots. Ids are `u32`, issued in order and never reused; the map keeps
//! only the window from the lowest live id to the newest, so that an emitter and a drain
//! running for ever (ids growing without bound, the oldest particles removed first) keep its
//! memory flat instead of one entry per id ever issued.

/// The slot of a removed particle (and of no particle).
pub(crate) const NO_INDEX: u32 = u32::MAX;

/// Ids `base..base + slots.len()` and their slots ([`NO_INDEX`] for a removed particle).
#[derive(Debug, Clone, Default)]
pub(crate) struct IdMap {
    /// The lowest id still in the window.
    base: u32,
    /// Slot of id `base + k`.
    slots: Vec<u32>,
    /// Entries at the front of `slots` known to be [`NO_INDEX`].
    dead_front: usize,
}

/// The window is shifted once its removed front is this long and half of it, so that each
/// shift moves at most as many entries as were removed since the last.
const SHIFT_AT: usize = 1024;

impl IdMap {
    /// The map of a snapshot: ids `base..base + slots.len()`.
    pub fn from_parts(base: u32, slots: Vec<u32>) -> Self {
        let mut m = Self {
            base,
            slots,
            dead_front: 0,
        };
        m.advance_front();
        m
    }

    /// The lowest id of the window and the slots from it (for snapshots).
    pub fn parts(&self) -> (u32, &[u32]) {
        (self.base, &self.slots)
    }

    /// The id the next particle gets.
    pub fn next_id(&self) -> u64 {
        self.base as u64 + self.slots.len() as u64
    }

    /// Ids that can still be issued (ids are `u32`, never reused; `u32::MAX` is not issued).
    pub fn ids_left(&self) -> u64 {
        u32::MAX as u64 - self.next_id()
    }

    /// Issues the next id for a particle at `slot`. The caller checked [`IdMap::ids_left`].
    pub fn push(&mut self, slot: u32) -> u32 {
        let id = self.next_id();
        debug_assert!(id < u32::MAX as u64, "ids exhausted");
        self.slots.push(slot);
        id as u32
    }

    /// The slot of `id`, if it names a live particle.
    #[inline]
    pub fn get(&self, id: u32) -> Option<u32> {
        let k = id.checked_sub(self.base)? as usize;
        match self.slots.get(k) {
            Some(&s) if s != NO_INDEX => Some(s),
            _ => None,
        }
    }

    /// Points the live `id` at `slot`.
    #[inline]
    pub fn set(&mut self, id: u32, slot: u32) {
        let k = (id - self.base) as usize;
        self.slots[k] = slot;
    }

    /// Forgets `id` (its particle was removed); shifts the window past a long removed front.
    pub fn remove(&mut self, id: u32) {
        let Some(k) = id.checked_sub(self.base).map(|k| k as usize) else {
            return;
        };
        if k < self.slots.len() {
            self.slots[k] = NO_INDEX;
            if k == self.dead_front {
                self.advance_front();
            }
        }
    }

    fn advance_front(&mut self) {
        while self.dead_front < self.slots.len() && self.slots[self.dead_front] == NO_INDEX {
            self.dead_front += 1;
        }
        if self.dead_front >= SHIFT_AT && 2 * self.dead_front >= self.slots.len() {
            self.slots.drain(..self.dead_front);
            self.base += self.dead_front as u32;
            self.dead_front = 0;
        }
    }

    /// Reserves room for `n` more ids.
    pub fn reserve_exact(&mut self, n: usize) {
        self.slots.reserve_exact(n);
    }

    /// Bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.slots.capacity() * 4
    }

    /// Whether every entry is [`NO_INDEX`] or below `n` (a snapshot's check).
    pub fn slots_below(&self, n: usize) -> bool {
        self.slots
            .iter()
            .all(|&i| i == NO_INDEX || (i as usize) < n)
    }

    /// Whether `id` lies in the window (a snapshot's check).
    pub fn in_window(&self, id: u32) -> bool {
        id >= self.base && ((id - self.base) as usize) < self.slots.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_shifts_and_lookups_hold() {
        let mut m = IdMap::default();
        for s in 0..5000u32 {
            assert_eq!(m.push(s), s);
        }
        // remove the oldest 3000 out of order
        for id in (0..3000u32).rev() {
            m.remove(id);
        }
        assert_eq!(m.get(2999), None);
        assert_eq!(m.get(3000), Some(3000));
        assert!(
            m.parts().0 >= 1024,
            "the window shifted: base {}",
            m.parts().0
        );
        assert_eq!(m.next_id(), 5000);
        assert_eq!(m.push(7), 5000);
        assert_eq!(m.get(5000), Some(7));
        m.set(4000, 1);
        assert_eq!(m.get(4000), Some(1));
        assert_eq!(m.get(u32::MAX), None);
    }

    #[test]
    fn ids_run_out_at_u32_max() {
        let m = IdMap::from_parts(u32::MAX - 10, vec![NO_INDEX; 4]);
        assert_eq!(m.next_id(), u32::MAX as u64 - 6);
        assert_eq!(m.ids_left(), 6);
    }
}
