//! Test support shared by every crate of the workspace (issue #23): error assertions that name
//! the variant expected, not just `is_err()`.

/// Asserts that `result` matches `pattern` (an `Err(..)` pattern, with an optional `if` guard on
/// its bindings) and prints the error it got otherwise:
/// `assert_err!(parse(""), Err(BvhError { problem: BvhProblem::UnexpectedEnd { .. }, .. }))`.
#[macro_export]
macro_rules! assert_err {
    ($result:expr, $($pattern:tt)+) => {{
        let result = $result;
        assert!(
            matches!(&result, $($pattern)+),
            "expected {}, got {:?}",
            stringify!($($pattern)+),
            result.as_ref().err()
        );
    }};
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_matching_error_passes() {
        let result: Result<(), String> = Err("bad frame".into());
        crate::assert_err!(result, Err(m) if m.contains("frame"));
    }

    #[test]
    #[should_panic(expected = "got None")]
    fn an_ok_fails() {
        let result: Result<(), String> = Ok(());
        crate::assert_err!(result, Err(_));
    }

    #[test]
    #[should_panic(expected = "got Some(\"bad frame\")")]
    fn another_error_fails() {
        let result: Result<(), String> = Err("bad frame".into());
        crate::assert_err!(result, Err(m) if m.contains("joint"));
    }
}
