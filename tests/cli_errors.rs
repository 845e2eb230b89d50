//! Errors are one clear line with a non-zero exit, and a cause is not repeated (regression: errors
//! whose Display already included their source printed it twice).
#![allow(clippy::unwrap_used)] // tests may unwrap

use std::process::Command;

fn run(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_simucap"))
        .args(args)
        .output()
        .expect("run simucap");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn io_errors_are_one_line_without_repeated_causes() {
    let dir = std::env::temp_dir().join(format!("simucap-cli-errors-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let garbage = dir.join("garbage.rec");
    std::fs::write(&garbage, [0x13u8, 0x37, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9]).unwrap();
    let missing = dir.join("missing");
    let cases: Vec<Vec<String>> = vec![
        vec![
            "dataset".into(),
            "stats".into(),
            missing.display().to_string(),
        ],
        vec!["replay".into(), garbage.display().to_string()],
        vec!["replay".into(), missing.join("x.rec").display().to_string()],
        vec![
            "sniff".into(),
            "--serial".into(),
            missing.join("tty").display().to_string(),
        ],
    ];
    for args in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, err) = run(&args);
        assert_eq!(code, 1, "{args:?}: {err}");
        let err = err.trim_end();
        assert_eq!(err.lines().count(), 1, "{args:?}: not one line: {err}");
        assert!(err.starts_with("error: "), "{args:?}: {err}");
        for cause in ["No such file or directory", "bad magic"] {
            assert!(
                err.matches(cause).count() <= 1,
                "{args:?}: cause repeated: {err}"
            );
        }
        assert!(
            !err.contains("panicked") && !err.contains("RUST_BACKTRACE"),
            "{err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn usage_errors_exit_2_with_one_line() {
    let (code, err) = run(&["bench", "--stage", "no-such-stage"]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}
