//! qcsac._sim
