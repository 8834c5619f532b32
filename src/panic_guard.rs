//! Panics inside a library on malformed input (the exr crate asserts on some lying headers)
//! caught and turned into the one-line error of bad input. While a closure runs under
//! [`catch`], the CLI's panic hook stays quiet: the error is reported once, by the caller.

use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};

thread_local! {
    static CATCHING: Cell<bool> = const { Cell::new(false) };
}

/// Whether this thread is inside [`catch`] (the panic hook then prints nothing).
pub fn catching() -> bool {
    CATCHING.with(Cell::get)
}

/// Run `f`; a panic becomes `Err` with its message.
pub fn catch<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    let outer = CATCHING.with(|c| c.replace(true));
    let result = catch_unwind(AssertUnwindSafe(f));
    CATCHING.with(|c| c.set(outer));
    result.map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic".into())
            .replace('\n', " ")
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_panic_becomes_its_message_and_the_flag_is_restored() {
        let r: Result<(), String> = super::catch(|| panic!("line\nbroken"));
        assert_eq!(r.unwrap_err(), "line broken");
        assert!(!super::catching());
        assert_eq!(super::catch(|| 7).unwrap(), 7);
    }
}
