//! The words of a header (MODEL.md 7: channels are matched to motors by name or number):
//! split on punctuation, camelCase and digits, then read against a vocabulary of
//! current, motor, side, total and not-a-current words in the languages labs write.

/// Words of a header: split on punctuation, camelCase and letter/digit boundaries,
/// lowercase (`curL` → cur, l; `1st motor current` → 1, st, motor, current).
pub(super) fn words(name: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut word = String::new();
    let mut prev: Option<char> = None;
    for c in name.chars() {
        if !c.is_alphanumeric() {
            if !word.is_empty() {
                out.push(std::mem::take(&mut word));
            }
            prev = None;
            continue;
        }
        if let Some(p) = prev {
            let boundary = (p.is_lowercase() && c.is_uppercase())
                || (p.is_ascii_digit() != c.is_ascii_digit());
            if boundary && !word.is_empty() {
                out.push(std::mem::take(&mut word));
            }
        }
        word.extend(c.to_lowercase());
        prev = Some(c);
    }
    if !word.is_empty() {
        out.push(word);
    }
    // Device names that split into words of their own: REV's `SparkMax` is no `max`,
    // CTRE's `TalonSRX` / `TalonFX` and Basicmicro's `RoboClaw` one device each.
    let mut merged: Vec<String> = Vec::with_capacity(out.len());
    for w in out {
        match (merged.last().map(String::as_str), w.as_str()) {
            (Some("spark"), "max" | "flex")
            | (Some("talon"), "srx" | "fx")
            | (Some("robo"), "claw") => {
                merged.last_mut().expect("a word").push_str(&w);
            }
            _ => merged.push(w),
        }
    }
    merged
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Word {
    Current,
    Motor,
    /// A motor-like word that names a current only with a current unit (`ch1`, `wheel 2`).
    WeakMotor,
    Side(Side),
    Total,
    Filler,
    Ordinal,
    /// A word of something that is not a measured current (set-point, speed, position, …).
    Exclude,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Side {
    Left,
    Right,
    Front,
    Rear,
    FrontLeft,
    FrontRight,
    RearLeft,
    RearRight,
}

pub(super) const VOCABULARY: &[(&str, Word)] = &[
    ("cur", Word::Current),
    ("curr", Word::Current),
    ("current", Word::Current),
    ("currents", Word::Current),
    ("i", Word::Current),
    ("amp", Word::Current),
    ("amps", Word::Current),
    ("ampere", Word::Current),
    ("strom", Word::Current),
    ("corriente", Word::Current),
    ("courant", Word::Current),
    ("intensité", Word::Current),
    ("intensite", Word::Current),
    ("corrente", Word::Current),
    ("stroom", Word::Current),
    ("prad", Word::Current),
    ("prąd", Word::Current),
    ("a", Word::WeakMotor),
    ("m", Word::Motor),
    ("mot", Word::Motor),
    ("motor", Word::Motor),
    ("mtr", Word::Motor),
    ("moteur", Word::Motor),
    ("motore", Word::Motor),
    ("drive", Word::Motor),
    ("ch", Word::WeakMotor),
    ("chan", Word::WeakMotor),
    ("channel", Word::WeakMotor),
    ("kanal", Word::WeakMotor),
    ("wheel", Word::WeakMotor),
    ("w", Word::WeakMotor),
    ("l", Word::Side(Side::Left)),
    ("r", Word::Side(Side::Right)),
    ("left", Word::Side(Side::Left)),
    ("right", Word::Side(Side::Right)),
    ("links", Word::Side(Side::Left)),
    ("rechts", Word::Side(Side::Right)),
    ("front", Word::Side(Side::Front)),
    ("rear", Word::Side(Side::Rear)),
    ("back", Word::Side(Side::Rear)),
    ("fl", Word::Side(Side::FrontLeft)),
    ("lf", Word::Side(Side::FrontLeft)),
    ("fr", Word::Side(Side::FrontRight)),
    ("rf", Word::Side(Side::FrontRight)),
    ("rl", Word::Side(Side::RearLeft)),
    ("bl", Word::Side(Side::RearLeft)),
    ("lr", Word::Side(Side::RearLeft)),
    ("lb", Word::Side(Side::RearLeft)),
    ("rr", Word::Side(Side::RearRight)),
    ("br", Word::Side(Side::RearRight)),
    ("rb", Word::Side(Side::RearRight)),
    ("total", Word::Total),
    ("tot", Word::Total),
    ("sum", Word::Total),
    ("bus", Word::Total),
    ("bat", Word::Total),
    ("batt", Word::Total),
    ("battery", Word::Total),
    ("supply", Word::Total),
    ("overall", Word::Total),
    ("robot", Word::Total),
    ("all", Word::Total),
    ("st", Word::Ordinal),
    ("nd", Word::Ordinal),
    ("rd", Word::Ordinal),
    ("th", Word::Ordinal),
    ("of", Word::Filler),
    ("no", Word::Filler),
    ("nr", Word::Filler),
    ("num", Word::Filler),
    ("number", Word::Filler),
    ("the", Word::Filler),
    ("measured", Word::Filler),
    ("meas", Word::Filler),
    ("actual", Word::Filler),
    ("act", Word::Filler),
    ("ist", Word::Filler),
    ("filtered", Word::Filler),
    ("filt", Word::Filler),
    ("sensor", Word::Filler),
    ("hall", Word::Filler),
    ("value", Word::Filler),
    ("val", Word::Filler),
    ("de", Word::Filler),
    // `rostopic echo -p` prefixes every message field: `field.current_m1`.
    ("field", Word::Filler),
    ("data", Word::Filler),
    ("del", Word::Filler),
    ("set", Word::Exclude),
    ("setpoint", Word::Exclude),
    ("sp", Word::Exclude),
    ("soll", Word::Exclude),
    ("target", Word::Exclude),
    ("tgt", Word::Exclude),
    ("goal", Word::Exclude),
    ("cmd", Word::Exclude),
    ("command", Word::Exclude),
    ("commanded", Word::Exclude),
    ("ref", Word::Exclude),
    ("reference", Word::Exclude),
    ("des", Word::Exclude),
    ("desired", Word::Exclude),
    ("demand", Word::Exclude),
    ("req", Word::Exclude),
    ("request", Word::Exclude),
    ("limit", Word::Exclude),
    ("lim", Word::Exclude),
    ("max", Word::Exclude),
    ("min", Word::Exclude),
    ("vel", Word::Exclude),
    ("velocity", Word::Exclude),
    ("speed", Word::Exclude),
    ("spd", Word::Exclude),
    ("rpm", Word::Exclude),
    ("omega", Word::Exclude),
    ("pos", Word::Exclude),
    ("position", Word::Exclude),
    ("enc", Word::Exclude),
    ("encoder", Word::Exclude),
    ("tick", Word::Exclude),
    ("ticks", Word::Exclude),
    ("count", Word::Exclude),
    ("counts", Word::Exclude),
    ("angle", Word::Exclude),
    ("ang", Word::Exclude),
    ("theta", Word::Exclude),
    ("yaw", Word::Exclude),
    ("heading", Word::Exclude),
    ("pwm", Word::Exclude),
    ("duty", Word::Exclude),
    ("volt", Word::Exclude),
    ("voltage", Word::Exclude),
    ("power", Word::Exclude),
    ("pow", Word::Exclude),
    ("temp", Word::Exclude),
    ("temperature", Word::Exclude),
    ("torque", Word::Exclude),
    ("trq", Word::Exclude),
    ("err", Word::Exclude),
    ("error", Word::Exclude),
    ("offset", Word::Exclude),
    ("pix", Word::Exclude),
    ("cam", Word::Exclude),
    ("camera", Word::Exclude),
    ("gyro", Word::Exclude),
    ("acc", Word::Exclude),
    ("accel", Word::Exclude),
    ("odom", Word::Exclude),
    ("x", Word::Exclude),
    ("y", Word::Exclude),
    ("z", Word::Exclude),
    ("time", Word::Exclude),
    // A charge drawn so far is no current (ArduPilot's `CurrTot` and PX4's
    // `discharged_mah` are mAh used).
    ("mah", Word::Exclude),
    ("ah", Word::Exclude),
    ("charge", Word::Exclude),
    ("discharged", Word::Exclude),
    ("consumed", Word::Exclude),
    ("used", Word::Exclude),
    ("motors", Word::Motor),
    // Motor controllers, one per motor (`ODrive 0 Current`, `RoboClaw M1 Current`,
    // `Talon 1 Current`, `SparkMax Current`): a device word is a motor word.
    ("odrive", Word::Motor),
    ("roboclaw", Word::Motor),
    ("talon", Word::Motor),
    ("talonsrx", Word::Motor),
    ("talonfx", Word::Motor),
    ("spark", Word::Motor),
    ("sparkmax", Word::Motor),
    ("sparkflex", Word::Motor),
    ("vesc", Word::Motor),
    ("victor", Word::Motor),
    ("falcon", Word::Motor),
    ("sabertooth", Word::Motor),
    ("dynamixel", Word::Motor),
    ("controller", Word::Filler),
    ("dc", Word::Filler),
    ("present", Word::Filler),
    ("id", Word::Filler),
    ("iq", Word::Current),
    // PX4's `esc[0].esc_current`, ODrive's `axis0.motor.foc.Iq_measured`, a Teensy's
    // `ina1_mA` (an INA219 per motor), VESC's `current_in` (the controller's input).
    ("esc", Word::Motor),
    ("axis", Word::WeakMotor),
    ("foc", Word::Filler),
    ("ina", Word::WeakMotor),
    ("in", Word::Total),
    ("input", Word::Total),
    // ArduPilot's `Inst`: which battery or ESC a row is of (not `in` + `st`).
    ("inst", Word::Exclude),
    ("instance", Word::Exclude),
];

pub(super) fn vocabulary(word: &str) -> Option<Word> {
    VOCABULARY.iter().find(|(w, _)| *w == word).map(|&(_, k)| k)
}

/// A run of letters as vocabulary words (`motorstrom` → motor, strom; `xsetspeed` → x,
/// set, speed), the split with the fewest words; None when it does not split.
pub(super) fn segment(text: &str) -> Option<Vec<Word>> {
    let chars: Vec<(usize, char)> = text.char_indices().collect();
    let n = chars.len();
    let at = |k: usize| chars.get(k).map(|(b, _)| *b).unwrap_or(text.len());
    // best[k]: the fewest words covering text[..k], and the previous cut.
    let mut best: Vec<Option<(usize, usize, Word)>> = vec![None; n + 1];
    best[0] = Some((0, 0, Word::Filler));
    for end in 1..=n {
        for start in 0..end {
            let Some((count, _, _)) = best[start] else {
                continue;
            };
            if let Some(w) = vocabulary(&text[at(start)..at(end)])
                && best[end].is_none_or(|(c, _, _)| count + 1 < c)
            {
                best[end] = Some((count + 1, start, w));
            }
        }
    }
    let mut out = Vec::new();
    let mut k = n;
    while k > 0 {
        let (_, start, w) = best[k]?;
        out.push(w);
        k = start;
    }
    out.reverse();
    Some(out)
}

/// A name in lowercase letters and digits only (`Time (ms)` → `timems`).
pub(super) fn compact(name: &str) -> String {
    name.to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric())
        .collect()
}
