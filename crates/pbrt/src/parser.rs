//! The directive parser and pbrt-v3's graphics-state machine (api.cpp semantics).

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::error::{Error, Loc, Warning};
use crate::lexer::{Lexer, Token, TokenKind};
use crate::math::{self, Matrix4, IDENTITY};
use crate::params::{Param, ParamSet, ParamType, ParamValue};
use crate::scene::{
    CameraDesc, Directive, InstanceDesc, LightDesc, MaterialDesc, MediumDesc, MediumInterfaceDesc, SceneDesc,
    ShapeDesc, TextureDesc, TextureScope,
};

/// Deepest `Include` nesting accepted (loops are detected separately).
const MAX_INCLUDE_DEPTH: usize = 64;

pub(crate) fn parse_file(path: &Path) -> Result<SceneDesc, Error> {
    let bytes = crate::error::read_regular_file(path).map_err(|e| Error::io(path, &e))?;
    parse_bytes(&bytes, path)
}

pub(crate) fn parse_bytes(bytes: &[u8], path: &Path) -> Result<SceneDesc, Error> {
    let file = Arc::new(path.to_path_buf());
    let base_dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut p = Parser {
        toks: Tokens {
            stack: vec![Lexer::new(bytes, file.clone())],
            names: vec![canonical(path)],
            peeked: None,
            eof_loc: Loc::new(file, 1, 1),
        },
        scene: SceneDesc {
            base_dir,
            files: vec![path.to_path_buf()],
            ..SceneDesc::default()
        },
        ctm: IDENTITY,
        active_start: true,
        active_end: true,
        gs: GraphicsState::default(),
        frames: Vec::new(),
        in_world: false,
        ended: false,
        current_object: None,
        warned_once: HashSet::new(),
        seen_directive: false,
        camera_medium: None,
    };
    p.run()?;
    p.resolve_camera_medium()?;
    Ok(p.scene)
}

/// Every directive the parser knows (pbrt-v3's, and the pbrt-v4 ones it accepts and ignores);
/// any other is an error. `docs/pbrt-v3-support.md` lists what each does (a test checks it
/// names exactly these).
pub const DIRECTIVES: &[&str] = &[
    "AttributeBegin",
    "AttributeEnd",
    "ActiveTransform",
    "AreaLightSource",
    "Accelerator",
    "Camera",
    "ColorSpace",
    "ConcatTransform",
    "CoordinateSystem",
    "CoordSysTransform",
    "Film",
    "Identity",
    "Import",
    "Include",
    "Integrator",
    "LightSource",
    "LookAt",
    "MakeNamedMaterial",
    "MakeNamedMedium",
    "Material",
    "MediumInterface",
    "NamedMaterial",
    "ObjectBegin",
    "ObjectEnd",
    "ObjectInstance",
    "Option",
    "PixelFilter",
    "ReverseOrientation",
    "Rotate",
    "Sampler",
    "Scale",
    "Shape",
    "Texture",
    "Transform",
    "TransformBegin",
    "TransformEnd",
    "TransformTimes",
    "Translate",
    "WorldBegin",
    "WorldEnd",
];

/// The message for an unknown directive `word`: it names the nearest known directive (by edit
/// distance, ignoring case).
fn unknown_directive(word: &str) -> String {
    let lower = word.to_ascii_lowercase();
    let (nearest, d) = DIRECTIVES
        .iter()
        .map(|k| (*k, edit_distance(&lower, &k.to_ascii_lowercase())))
        .min_by_key(|&(_, d)| d)
        .expect("DIRECTIVES is not empty");
    let close = d <= 2.max(nearest.chars().count() / 3);
    if close {
        format!("unknown directive '{word}': did you mean '{nearest}'?")
    } else {
        format!(
            "unknown directive '{word}' (the nearest known directive is '{nearest}'; the scene format is pbrt-v3's)"
        )
    }
}

/// Levenshtein distance between `a` and `b`, in characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = if ca == *cb { prev } else { 1 + prev.min(cur).min(row[j]) };
            prev = cur;
        }
    }
    row[b.len()]
}

fn canonical(p: &Path) -> PathBuf {
    std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf())
}

/// Tokens from a stack of files (the main file and the includes being read).
struct Tokens<'a> {
    stack: Vec<Lexer<'a>>,
    names: Vec<PathBuf>,
    peeked: Option<Token>,
    eof_loc: Loc,
}

impl<'a> Tokens<'a> {
    /// The next token of the current file: at the end of an included file this is `None` (a
    /// directive cannot continue into the including file, so a truncated include is reported
    /// in that file); [`next_directive`](Self::next_directive) moves on to the including file.
    fn next(&mut self) -> Result<Option<Token>, Error> {
        self.pull(false)
    }

    /// The next token, continuing into the including file at the end of an included one.
    fn next_directive(&mut self) -> Result<Option<Token>, Error> {
        self.pull(true)
    }

    fn pull(&mut self, cross_files: bool) -> Result<Option<Token>, Error> {
        if let Some(t) = self.peeked.take() {
            return Ok(Some(t));
        }
        while let Some(lex) = self.stack.last_mut() {
            if let Some(t) = lex.next_token()? {
                return Ok(Some(t));
            }
            self.eof_loc = lex.loc();
            if !cross_files && self.stack.len() > 1 {
                return Ok(None);
            }
            self.stack.pop();
            self.names.pop();
        }
        Ok(None)
    }

    fn peek(&mut self) -> Result<Option<&Token>, Error> {
        if self.peeked.is_none() {
            self.peeked = self.next()?;
        }
        Ok(self.peeked.as_ref())
    }
}

#[derive(Debug, Clone, Default)]
struct GraphicsState {
    material: Option<usize>,
    /// The names of the current `MediumInterface` ("" = vacuum) and where it was given.
    media: Option<MediumNames>,
    area_light: Option<Directive>,
    reverse_orientation: bool,
    named_materials: Arc<HashMap<String, usize>>,
    textures: Arc<TextureScope>,
}

/// The medium names of a `MediumInterface "inside" "outside"` directive.
#[derive(Debug, Clone)]
struct MediumNames {
    inside: String,
    outside: String,
    loc: Loc,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FrameKind {
    Attribute,
    Transform,
    Object,
}

impl FrameKind {
    fn begin(self) -> &'static str {
        match self {
            FrameKind::Attribute => "AttributeBegin",
            FrameKind::Transform => "TransformBegin",
            FrameKind::Object => "ObjectBegin",
        }
    }
    fn end(self) -> &'static str {
        match self {
            FrameKind::Attribute => "AttributeEnd",
            FrameKind::Transform => "TransformEnd",
            FrameKind::Object => "ObjectEnd",
        }
    }
}

struct Frame {
    kind: FrameKind,
    loc: Loc,
    ctm: Matrix4,
    active_start: bool,
    active_end: bool,
    gs: Option<GraphicsState>,
}

struct Parser<'a> {
    toks: Tokens<'a>,
    scene: SceneDesc,
    ctm: Matrix4,
    active_start: bool,
    active_end: bool,
    gs: GraphicsState,
    frames: Vec<Frame>,
    in_world: bool,
    ended: bool,
    current_object: Option<(String, Loc)>,
    warned_once: HashSet<&'static str>,
    /// Some directive was read (an empty file is an error).
    seen_directive: bool,
    /// The outside medium's name at `Camera` and where `Camera` is (resolved at the end).
    camera_medium: Option<(String, Loc)>,
}

/// Values collected for one parameter before type conversion.
enum Raw {
    Empty,
    Nums(Vec<f64>),
    Strs(Vec<String>),
}

impl<'a> Parser<'a> {
    fn warn(&mut self, loc: &Loc, msg: impl Into<String>) {
        self.scene.warnings.push(Warning {
            loc: loc.clone(),
            message: msg.into(),
        });
    }

    fn warn_once(&mut self, key: &'static str, loc: &Loc, msg: impl Into<String>) {
        if self.warned_once.insert(key) {
            self.warn(loc, msg);
        }
    }

    /// The index of the medium called `name` (`""`: vacuum), or an error at `at` that says
    /// where the `MediumInterface` naming it is.
    fn medium_index(&self, name: &str, what: &str, names: &MediumNames, at: &Loc) -> Result<Option<usize>, Error> {
        if name.is_empty() {
            return Ok(None);
        }
        match self.scene.named_media.get(name) {
            Some(&i) => Ok(Some(i)),
            None => Err(Error::at(
                at,
                format!(
                    "{what}: no medium named \"{name}\" (named by the MediumInterface at {}:{}; \
                     MakeNamedMedium must come first)",
                    names.loc.line, names.loc.col
                ),
            )),
        }
    }

    /// The current `MediumInterface` resolved to medium indices, for a directive at `at`.
    fn medium_interface(&self, what: &str, at: &Loc) -> Result<MediumInterfaceDesc, Error> {
        let Some(names) = &self.gs.media else {
            return Ok(MediumInterfaceDesc::default());
        };
        Ok(MediumInterfaceDesc {
            inside: self.medium_index(&names.inside, what, names, at)?,
            outside: self.medium_index(&names.outside, what, names, at)?,
        })
    }

    /// The camera's medium, named at `Camera`, resolved once the whole file is read (pbrt-v3
    /// looks it up when it builds the camera, at the end of the world block).
    fn resolve_camera_medium(&mut self) -> Result<(), Error> {
        let Some((name, loc)) = self.camera_medium.take() else {
            return Ok(());
        };
        let i = self.scene.named_media.get(&name).copied().ok_or_else(|| {
            Error::at(
                &loc,
                format!("Camera: the camera's medium \"{name}\" is never defined by MakeNamedMedium"),
            )
        })?;
        if let Some(c) = &mut self.scene.camera {
            c.medium = Some(i);
        }
        Ok(())
    }

    fn unexpected_eof(&self, expected: &str) -> Error {
        Error::at(
            &self.toks.eof_loc,
            format!("expected {expected} but reached the end of the file"),
        )
    }

    fn expect_string(&mut self, what: &str, after: &str) -> Result<(String, Loc), Error> {
        match self.toks.next()? {
            Some(Token {
                kind: TokenKind::Str(s),
                loc,
            }) => Ok((s, loc)),
            Some(t) => Err(Error::at(
                &t.loc,
                format!(
                    "expected a quoted string ({what}) after '{after}' but found {}",
                    t.kind.describe()
                ),
            )),
            None => Err(self.unexpected_eof(&format!("a quoted string ({what}) after '{after}'"))),
        }
    }

    fn expect_num(&mut self, after: &str) -> Result<f64, Error> {
        match self.toks.next()? {
            Some(Token {
                kind: TokenKind::Num(v),
                ..
            }) => Ok(v),
            Some(t) => Err(Error::at(
                &t.loc,
                format!(
                    "expected a number (argument of '{after}') but found {}",
                    t.kind.describe()
                ),
            )),
            None => Err(self.unexpected_eof(&format!("a number (argument of '{after}')"))),
        }
    }

    /// `n` numbers, optionally enclosed in brackets (brackets are required by pbrt-v3 for
    /// Transform/ConcatTransform and accepted here everywhere).
    fn nums<const N: usize>(&mut self, after: &str) -> Result<[f64; N], Error> {
        let bracket = matches!(
            self.toks.peek()?,
            Some(Token {
                kind: TokenKind::LBracket,
                ..
            })
        );
        let open = if bracket { self.toks.next()? } else { None };
        let mut out = [0.0; N];
        for v in out.iter_mut() {
            *v = self.expect_num(after)?;
        }
        if let Some(open) = open {
            match self.toks.next()? {
                Some(Token {
                    kind: TokenKind::RBracket,
                    ..
                }) => {}
                Some(t) => {
                    return Err(Error::at(
                        &t.loc,
                        format!(
                            "expected ']' after the {N} numbers of '{after}' (the '[' is at {}:{}) but found {}",
                            open.loc.line,
                            open.loc.col,
                            t.kind.describe()
                        ),
                    ))
                }
                None => return Err(self.unexpected_eof(&format!("']' closing the numbers of '{after}'"))),
            }
        }
        Ok(out)
    }

    fn param_list(&mut self) -> Result<ParamSet, Error> {
        let mut ps = ParamSet::new();
        loop {
            match self.toks.peek()? {
                Some(Token {
                    kind: TokenKind::Str(_),
                    ..
                }) => {}
                _ => return Ok(ps),
            }
            let Some(Token {
                kind: TokenKind::Str(decl),
                loc,
            }) = self.toks.next()?
            else {
                unreachable!("peeked a string")
            };
            let param = self.param(&decl, loc)?;
            ps.add(param);
        }
    }

    fn param(&mut self, decl: &str, loc: Loc) -> Result<Param, Error> {
        let mut words = decl.split_whitespace();
        let Some(tyword) = words.next() else {
            return Err(Error::at(
                &loc,
                format!("empty parameter declaration \"{decl}\" (expected \"type name\", e.g. \"float fov\")"),
            ));
        };
        let Some(ty) = ParamType::from_word(tyword) else {
            return Err(Error::at(
                &loc,
                format!(
                    "unknown parameter type '{tyword}' in \"{decl}\" (expected integer, float, point2, vector2, point3, vector3, normal, rgb, color, xyz, spectrum, blackbody, bool, string or texture)"
                ),
            ));
        };
        let Some(name) = words.next() else {
            return Err(Error::at(
                &loc,
                format!("parameter declaration \"{decl}\" has no name (expected \"type name\")"),
            ));
        };
        if let Some(extra) = words.next() {
            return Err(Error::at(
                &loc,
                format!("unexpected '{extra}' after the name in parameter declaration \"{decl}\""),
            ));
        }
        let name = name.to_string();
        let shown = format!("{} {name}", ty.name());
        let raw = self.values(&shown)?;
        let value = self.convert(ty, &shown, raw, &loc)?;
        Ok(Param {
            name,
            ty,
            value,
            loc,
            used: Default::default(),
        })
    }

    /// The value(s) after a declaration: `[ ... ]` or a single number or string.
    fn values(&mut self, shown: &str) -> Result<Raw, Error> {
        let mut raw = Raw::Empty;
        let first = match self.toks.next()? {
            Some(t) => t,
            None => return Err(self.unexpected_eof(&format!("a value for parameter '{shown}'"))),
        };
        match first.kind {
            TokenKind::LBracket => loop {
                let t = match self.toks.next()? {
                    Some(t) => t,
                    None => {
                        return Err(Error::at(
                            &first.loc,
                            format!("unterminated array: the '[' of parameter '{shown}' is never closed by ']'"),
                        ))
                    }
                };
                if t.kind == TokenKind::RBracket {
                    return Ok(raw);
                }
                Self::push_value(&mut raw, t, shown, Some(&first.loc))?;
            },
            _ => {
                Self::push_value(&mut raw, first, shown, None)?;
                Ok(raw)
            }
        }
    }

    fn push_value(raw: &mut Raw, t: Token, shown: &str, open: Option<&Loc>) -> Result<(), Error> {
        let mixed = || {
            Error::at(
                &t.loc,
                format!("mixed numbers and strings in the value of parameter '{shown}'"),
            )
        };
        match t.kind {
            TokenKind::Num(v) => match raw {
                Raw::Empty => *raw = Raw::Nums(vec![v]),
                Raw::Nums(n) => n.push(v),
                Raw::Strs(_) => return Err(mixed()),
            },
            TokenKind::Str(ref s) => {
                let s = s.clone();
                match raw {
                    Raw::Empty => *raw = Raw::Strs(vec![s]),
                    Raw::Strs(n) => n.push(s),
                    Raw::Nums(_) => return Err(mixed()),
                }
            }
            TokenKind::Word(ref w) if w == "true" || w == "false" => {
                let s = w.clone();
                match raw {
                    Raw::Empty => *raw = Raw::Strs(vec![s]),
                    Raw::Strs(n) => n.push(s),
                    Raw::Nums(_) => return Err(mixed()),
                }
            }
            ref k => {
                let msg = match open {
                    Some(o) => format!(
                        "expected a number, a string or ']' in the value of parameter '{shown}' (the '[' is at {}:{}) but found {}",
                        o.line,
                        o.col,
                        k.describe()
                    ),
                    None => format!(
                        "expected a value for parameter '{shown}' ('[', a number or a quoted string) but found {}",
                        k.describe()
                    ),
                };
                return Err(Error::at(&t.loc, msg));
            }
        }
        Ok(())
    }

    fn convert(&mut self, ty: ParamType, shown: &str, raw: Raw, loc: &Loc) -> Result<ParamValue, Error> {
        let want_strings = matches!(ty, ParamType::String | ParamType::Texture | ParamType::Bool);
        match (&raw, want_strings, ty) {
            (Raw::Strs(_), false, t) if t != ParamType::Spectrum => {
                return Err(Error::at(
                    loc,
                    format!("parameter '{shown}' expects numbers but its value is a string"),
                ))
            }
            (Raw::Nums(_), true, _) => {
                return Err(Error::at(
                    loc,
                    format!("parameter '{shown}' expects quoted strings but its value is a number"),
                ))
            }
            _ => {}
        }
        let arity = ty.arity();
        Ok(match ty {
            ParamType::Integer => {
                let v = match raw {
                    Raw::Nums(v) => v,
                    _ => Vec::new(),
                };
                if v.iter().any(|x| x.fract() != 0.0) {
                    self.warn(
                        loc,
                        format!("non-integer value for parameter '{shown}' truncated (as pbrt-v3 does)"),
                    );
                }
                ParamValue::Int(v.iter().map(|x| x.trunc() as i64).collect())
            }
            ParamType::Bool => {
                let v = match raw {
                    Raw::Strs(v) => v,
                    _ => Vec::new(),
                };
                let mut out = Vec::with_capacity(v.len());
                for s in &v {
                    match s.as_str() {
                        "true" => out.push(true),
                        "false" => out.push(false),
                        other => {
                            return Err(Error::at(
                                loc,
                                format!(
                                "invalid value \"{other}\" for parameter '{shown}' (expected \"true\" or \"false\")"
                            ),
                            ))
                        }
                    }
                }
                ParamValue::Bool(out)
            }
            ParamType::String => ParamValue::Str(match raw {
                Raw::Strs(v) => v,
                _ => Vec::new(),
            }),
            ParamType::Texture => {
                let v = match raw {
                    Raw::Strs(v) => v,
                    _ => Vec::new(),
                };
                if v.len() != 1 {
                    return Err(Error::at(
                        loc,
                        format!("parameter '{shown}' needs exactly one texture name, found {}", v.len()),
                    ));
                }
                ParamValue::Str(v)
            }
            ParamType::Spectrum if matches!(raw, Raw::Strs(_)) => {
                let v = match raw {
                    Raw::Strs(v) => v,
                    _ => Vec::new(),
                };
                self.warn(
                    loc,
                    format!(
                        "named or file spectrum {:?} for parameter '{shown}' is not supported; the parameter is ignored",
                        v
                    ),
                );
                ParamValue::Str(v)
            }
            _ => {
                let v = match raw {
                    Raw::Nums(v) => v,
                    _ => Vec::new(),
                };
                if v.len() % arity != 0 {
                    let what = match ty {
                        ParamType::Blackbody => "(temperature, scale) pairs".to_string(),
                        ParamType::Spectrum => "(wavelength, value) pairs".to_string(),
                        _ => format!("a multiple of {arity}"),
                    };
                    return Err(Error::at(
                        loc,
                        format!("parameter '{shown}' has {} values, which is not {what}", v.len()),
                    ));
                }
                ParamValue::Float(v)
            }
        })
    }

    fn require_world(&self, name: &str, loc: &Loc) -> Result<(), Error> {
        if self.in_world {
            Ok(())
        } else {
            Err(Error::at(
                loc,
                format!("'{name}' is only allowed inside the world block (after WorldBegin)"),
            ))
        }
    }

    fn require_options(&self, name: &str, loc: &Loc) -> Result<(), Error> {
        if self.in_world {
            Err(Error::at(
                loc,
                format!("'{name}' is only allowed before WorldBegin (in the options block)"),
            ))
        } else {
            Ok(())
        }
    }

    fn apply(&mut self, m: Matrix4, replace: bool) {
        if self.active_start {
            self.ctm = if replace { m } else { math::mul(&self.ctm, &m) };
        }
    }

    /// The `string type` of a `MakeNamed…` directive (an error at it if there is none).
    fn type_param(d: &Directive, keyword: &str) -> Result<String, Error> {
        match d.params.find_string("type")? {
            Some(t) => Ok(t.to_string()),
            None => Err(Error::at(
                &d.loc,
                format!("{keyword} \"{}\" has no \"string type\" parameter", d.name),
            )),
        }
    }

    fn named_directive(&mut self, keyword: &str, what: &str, loc: &Loc) -> Result<Directive, Error> {
        let (name, _) = self.expect_string(what, keyword)?;
        let params = self.param_list()?;
        Ok(Directive {
            name,
            params,
            loc: loc.clone(),
        })
    }

    fn run(&mut self) -> Result<(), Error> {
        while let Some(tok) = self.toks.next_directive()? {
            let loc = tok.loc.clone();
            let word = match tok.kind {
                TokenKind::Word(w) => w,
                k => {
                    return Err(Error::at(
                        &loc,
                        format!(
                            "expected a directive (e.g. 'Shape', 'WorldBegin') but found {}",
                            k.describe()
                        ),
                    ))
                }
            };
            if self.ended {
                self.warn(
                    &loc,
                    format!(
                        "'{word}' after WorldEnd: the rest of the input is ignored (multiple frames are not supported)"
                    ),
                );
                return Ok(());
            }
            self.seen_directive = true;
            self.directive(&word, loc)?;
        }
        let end = self.toks.eof_loc.clone();
        for f in std::mem::take(&mut self.frames) {
            self.warn(
                &f.loc,
                format!("{} is never closed by {}", f.kind.begin(), f.kind.end()),
            );
        }
        if !self.seen_directive {
            return Err(Error::at(
                &end,
                "the scene is empty: no directives (a pbrt-v3 scene has at least WorldBegin)",
            ));
        }
        if !self.ended {
            if self.in_world {
                self.warn(&end, "missing WorldEnd at the end of the input");
            } else {
                return Err(Error::at(
                    &end,
                    "no WorldBegin: the scene has no world block (no shapes or lights can follow), \
                     so nothing would be rendered",
                ));
            }
        }
        Ok(())
    }

    fn directive(&mut self, word: &str, loc: Loc) -> Result<(), Error> {
        macro_rules! directive {
            ($what:expr) => {
                self.named_directive(word, $what, &loc)?
            };
        }
        match word {
            "Include" | "Import" => {
                let (name, nloc) = self.expect_string("a file name", word)?;
                self.include(&name, &nloc)?;
            }
            "Identity" => self.apply(IDENTITY, true),
            "Translate" => {
                let v = self.nums::<3>(word)?;
                self.apply(math::translate(v), false);
            }
            "Scale" => {
                let v = self.nums::<3>(word)?;
                self.apply(math::scale(v), false);
            }
            "Rotate" => {
                let v = self.nums::<4>(word)?;
                let m = math::rotate(v[0], [v[1], v[2], v[3]])
                    .ok_or_else(|| Error::at(&loc, "Rotate: the rotation axis is zero"))?;
                self.apply(m, false);
            }
            "LookAt" => {
                let v = self.nums::<9>(word)?;
                let m = math::look_at([v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]])
                    .ok_or_else(|| {
                        Error::at(
                            &loc,
                            "LookAt: the eye equals the look-at point, or the up vector is zero or parallel to the viewing direction",
                        )
                    })?;
                self.apply(m, false);
            }
            "Transform" | "ConcatTransform" => {
                let v = self.nums::<16>(word)?;
                let mut m = [[0.0; 4]; 4];
                for (i, x) in v.iter().enumerate() {
                    // The 16 numbers are the matrix in column-major order (pbrt-v3 transposes).
                    m[i % 4][i / 4] = *x;
                }
                self.apply(m, word == "Transform");
            }
            "CoordinateSystem" => {
                let (name, _) = self.expect_string("a coordinate system name", word)?;
                self.scene.named_coordinate_systems.insert(name, self.ctm);
            }
            "CoordSysTransform" => {
                let (name, _) = self.expect_string("a coordinate system name", word)?;
                match self.scene.named_coordinate_systems.get(&name) {
                    Some(m) => {
                        let m = *m;
                        self.apply(m, true);
                    }
                    None => self.warn(
                        &loc,
                        format!("unknown coordinate system \"{name}\"; CoordSysTransform ignored"),
                    ),
                }
            }
            "ActiveTransform" => {
                let t = self.toks.next()?;
                match t.as_ref().map(|t| &t.kind) {
                    Some(TokenKind::Word(w)) if w == "StartTime" => {
                        self.active_start = true;
                        self.active_end = false;
                    }
                    Some(TokenKind::Word(w)) if w == "EndTime" => {
                        self.active_start = false;
                        self.active_end = true;
                    }
                    Some(TokenKind::Word(w)) if w == "All" => {
                        self.active_start = true;
                        self.active_end = true;
                    }
                    Some(k) => {
                        return Err(Error::at(
                            &t.as_ref().map(|t| t.loc.clone()).unwrap_or(loc),
                            format!(
                                "expected StartTime, EndTime or All after 'ActiveTransform' but found {}",
                                k.describe()
                            ),
                        ))
                    }
                    None => return Err(self.unexpected_eof("StartTime, EndTime or All after 'ActiveTransform'")),
                }
                self.warn_once(
                    "motion",
                    &loc,
                    "motion blur is not supported: transforms use the start time only",
                );
            }
            "TransformTimes" => {
                self.nums::<2>(word)?;
                self.require_options(word, &loc)?;
                self.warn_once(
                    "motion",
                    &loc,
                    "motion blur is not supported: transforms use the start time only",
                );
            }
            "ReverseOrientation" => {
                self.require_world(word, &loc)?;
                self.gs.reverse_orientation = !self.gs.reverse_orientation;
            }
            "TransformBegin" | "AttributeBegin" => {
                let kind = if word == "TransformBegin" {
                    FrameKind::Transform
                } else {
                    FrameKind::Attribute
                };
                self.push_frame(kind, loc);
            }
            "TransformEnd" => self.pop_frame(FrameKind::Transform, &loc)?,
            "AttributeEnd" => self.pop_frame(FrameKind::Attribute, &loc)?,
            "Camera" => {
                let d = directive!("the camera type");
                self.require_options(word, &loc)?;
                let camera_to_world = math::inverse(&self.ctm)
                    .ok_or_else(|| Error::at(&loc, "the current transform at Camera (world to camera) is singular"))?;
                self.scene
                    .named_coordinate_systems
                    .insert("camera".to_string(), camera_to_world);
                self.camera_medium = self
                    .gs
                    .media
                    .as_ref()
                    .filter(|m| !m.outside.is_empty())
                    .map(|m| (m.outside.clone(), loc.clone()));
                self.scene.camera = Some(CameraDesc {
                    directive: d,
                    camera_to_world,
                    world_to_camera: self.ctm,
                    medium: None,
                });
            }
            "Film" | "Sampler" | "PixelFilter" | "Integrator" | "Accelerator" => {
                let d = directive!("the type");
                self.require_options(word, &loc)?;
                let slot = match word {
                    "Film" => &mut self.scene.film,
                    "Sampler" => &mut self.scene.sampler,
                    "PixelFilter" => &mut self.scene.filter,
                    "Integrator" => &mut self.scene.integrator,
                    _ => &mut self.scene.accelerator,
                };
                *slot = Some(d);
            }
            "ColorSpace" => {
                let (name, _) = self.expect_string("a colour space name", word)?;
                self.warn(
                    &loc,
                    format!("ColorSpace \"{name}\" ignored (pbrt-v4 directive; colours are linear sRGB)"),
                );
            }
            "Option" => {
                let ps = self.param_list()?;
                let names: Vec<String> = ps.params.iter().map(|p| p.decl()).collect();
                self.warn(
                    &loc,
                    format!("Option ignored (pbrt-v4 directive): {}", names.join(", ")),
                );
            }
            "WorldBegin" => {
                if self.in_world {
                    return Err(Error::at(
                        &loc,
                        "WorldBegin inside the world block (a second WorldBegin)",
                    ));
                }
                self.in_world = true;
                self.ctm = IDENTITY;
                self.active_start = true;
                self.active_end = true;
                self.scene
                    .named_coordinate_systems
                    .insert("world".to_string(), IDENTITY);
            }
            "WorldEnd" => {
                self.require_world(word, &loc)?;
                for f in std::mem::take(&mut self.frames) {
                    self.warn(
                        &f.loc,
                        format!("{} is never closed by {} before WorldEnd", f.kind.begin(), f.kind.end()),
                    );
                }
                self.ended = true;
            }
            "Material" => {
                let d = directive!("the material type");
                self.require_world(word, &loc)?;
                let idx = self.add_material(d.name, None, d.params, loc)?;
                self.gs.material = Some(idx);
            }
            "MakeNamedMaterial" => {
                let d = directive!("the material name");
                self.require_world(word, &loc)?;
                let ty = Self::type_param(&d, word)?;
                if self.gs.named_materials.contains_key(&d.name) {
                    self.warn(&loc, format!("named material \"{}\" redefined", d.name));
                }
                let idx = self.add_material(ty, Some(d.name.clone()), d.params, loc)?;
                Arc::make_mut(&mut self.gs.named_materials).insert(d.name.clone(), idx);
                self.scene.named_materials.insert(d.name, idx);
            }
            "NamedMaterial" => {
                let (name, _) = self.expect_string("a material name", word)?;
                self.require_world(word, &loc)?;
                match self.gs.named_materials.get(&name) {
                    Some(&i) => self.gs.material = Some(i),
                    None => {
                        return Err(Error::at(
                            &loc,
                            format!("NamedMaterial \"{name}\" is not defined{}", self.known_materials()),
                        ))
                    }
                }
            }
            "Texture" => {
                let (name, _) = self.expect_string("the texture name", word)?;
                let (kind, kloc) = self.expect_string("the texture type, \"float\" or \"spectrum\"", word)?;
                let d = directive!("the texture class");
                self.require_world(word, &loc)?;
                let kind = match kind.as_str() {
                    "float" => "float",
                    "spectrum" | "color" | "rgb" => "spectrum",
                    other => {
                        return Err(Error::at(
                            &kloc,
                            format!("unknown texture type \"{other}\" (expected \"float\" or \"spectrum\")"),
                        ))
                    }
                };
                let idx = self.scene.textures.len();
                self.scene.textures.push(TextureDesc {
                    name: name.clone(),
                    kind: kind.to_string(),
                    class: d.name,
                    params: d.params,
                    object_to_world: self.ctm,
                    texture_scope: self.gs.textures.clone(),
                    loc: loc.clone(),
                });
                let scope = Arc::make_mut(&mut self.gs.textures);
                let map = if kind == "float" {
                    &mut scope.float
                } else {
                    &mut scope.spectrum
                };
                if map.insert(name.clone(), idx).is_some() {
                    self.warn(&loc, format!("{kind} texture \"{name}\" redefined"));
                }
            }
            "LightSource" => {
                let d = directive!("the light type");
                self.require_world(word, &loc)?;
                let medium = self.medium_interface("LightSource", &loc)?.outside;
                self.scene.lights.push(LightDesc {
                    directive: d,
                    light_to_world: self.ctm,
                    medium,
                });
            }
            "AreaLightSource" => {
                let d = directive!("the area light type");
                self.require_world(word, &loc)?;
                self.gs.area_light = Some(d);
            }
            "Shape" => {
                let d = directive!("the shape type");
                self.require_world(word, &loc)?;
                let medium_interface = self.medium_interface("Shape", &loc)?;
                let mut shape = ShapeDesc {
                    medium_interface,
                    name: d.name,
                    params: d.params,
                    object_to_world: self.ctm,
                    reverse_orientation: self.gs.reverse_orientation,
                    material: self.gs.material,
                    area_light: self.gs.area_light.clone(),
                    texture_scope: self.gs.textures.clone(),
                    loc: loc.clone(),
                };
                match &self.current_object {
                    Some((obj, _)) => {
                        let obj = obj.clone();
                        if shape.area_light.take().is_some() {
                            self.warn(
                                &loc,
                                format!("area lights are not supported with object instancing (object \"{obj}\"); the shape does not emit"),
                            );
                        }
                        self.scene.objects.entry(obj).or_default().push(shape);
                    }
                    None => self.scene.shapes.push(shape),
                }
            }
            "ObjectBegin" => {
                let (name, _) = self.expect_string("the object name", word)?;
                self.require_world(word, &loc)?;
                if let Some((cur, cloc)) = &self.current_object {
                    return Err(Error::at(
                        &loc,
                        format!(
                            "ObjectBegin \"{name}\" inside the definition of object \"{cur}\" (begun at {}:{})",
                            cloc.line, cloc.col
                        ),
                    ));
                }
                if self.scene.objects.contains_key(&name) {
                    self.warn(&loc, format!("object \"{name}\" redefined"));
                }
                self.scene.objects.insert(name.clone(), Vec::new());
                self.push_frame(FrameKind::Object, loc.clone());
                self.current_object = Some((name, loc));
            }
            "ObjectEnd" => {
                self.require_world(word, &loc)?;
                self.pop_frame(FrameKind::Object, &loc)?;
                self.current_object = None;
            }
            "ObjectInstance" => {
                let (name, _) = self.expect_string("the object name", word)?;
                self.require_world(word, &loc)?;
                if let Some((cur, _)) = &self.current_object {
                    return Err(Error::at(
                        &loc,
                        format!("ObjectInstance \"{name}\" inside the definition of object \"{cur}\""),
                    ));
                }
                if !self.scene.objects.contains_key(&name) {
                    return Err(Error::at(&loc, format!("ObjectInstance: no object named \"{name}\"")));
                }
                self.scene.instances.push(InstanceDesc {
                    name,
                    instance_to_world: self.ctm,
                    loc,
                });
            }
            "MakeNamedMedium" => {
                let d = directive!("the medium name");
                let ty = Self::type_param(&d, word)?;
                if self.scene.named_media.contains_key(&d.name) {
                    self.warn(&loc, format!("named medium \"{}\" redefined", d.name));
                }
                self.scene.named_media.insert(d.name.clone(), self.scene.media.len());
                self.scene.media.push(MediumDesc {
                    name: d.name,
                    ty,
                    params: d.params,
                    medium_to_world: self.ctm,
                    loc,
                });
            }
            "MediumInterface" => {
                // One name means the same medium on both sides (pbrt-v3).
                let (inside, _) = self.expect_string("the interior medium name", word)?;
                let outside = match self.toks.peek()? {
                    Some(Token {
                        kind: TokenKind::Str(_),
                        ..
                    }) => self.expect_string("the exterior medium name", word)?.0,
                    _ => inside.clone(),
                };
                self.gs.media = Some(MediumNames { inside, outside, loc });
            }
            other => {
                // pbrt-v3 stops at an unknown directive too: a typo (`AreaLightSourc`) would
                // otherwise leave out what it meant and render a wrong image without a word.
                return Err(Error::at(&loc, unknown_directive(other)));
            }
        }
        Ok(())
    }

    fn known_materials(&self) -> String {
        let mut names: Vec<&String> = self.gs.named_materials.keys().collect();
        if names.is_empty() {
            return " (no named materials are defined here)".to_string();
        }
        names.sort();
        let shown: Vec<String> = names.iter().take(10).map(|n| format!("\"{n}\"")).collect();
        format!(
            " (defined here: {}{})",
            shown.join(", "),
            if names.len() > 10 { ", ..." } else { "" }
        )
    }

    fn add_material(&mut self, ty: String, name: Option<String>, params: ParamSet, loc: Loc) -> Result<usize, Error> {
        let mix = if ty == "mix" {
            let mut idx = [0usize; 2];
            for (i, key) in ["namedmaterial1", "namedmaterial2"].iter().enumerate() {
                let n = params
                    .find_string(key)?
                    .ok_or_else(|| Error::at(&loc, format!("mix material needs a \"string {key}\" parameter")))?;
                idx[i] = *self.gs.named_materials.get(n).ok_or_else(|| {
                    Error::at(
                        &loc,
                        format!(
                            "mix material: named material \"{n}\" ({key}) is not defined{}",
                            self.known_materials()
                        ),
                    )
                })?;
            }
            Some(idx)
        } else {
            None
        };
        self.scene.materials.push(MaterialDesc {
            ty,
            name,
            params,
            mix,
            texture_scope: self.gs.textures.clone(),
            loc,
        });
        Ok(self.scene.materials.len() - 1)
    }

    fn push_frame(&mut self, kind: FrameKind, loc: Loc) {
        self.frames.push(Frame {
            kind,
            loc,
            ctm: self.ctm,
            active_start: self.active_start,
            active_end: self.active_end,
            gs: (kind != FrameKind::Transform).then(|| self.gs.clone()),
        });
    }

    fn pop_frame(&mut self, kind: FrameKind, loc: &Loc) -> Result<(), Error> {
        match self.frames.last() {
            None => Err(Error::at(
                loc,
                format!("{} without a matching {}", kind.end(), kind.begin()),
            )),
            Some(f) if f.kind != kind => Err(Error::at(
                loc,
                format!(
                    "{} does not match the open {} at {}:{}",
                    kind.end(),
                    f.kind.begin(),
                    f.loc.line,
                    f.loc.col
                ),
            )),
            Some(_) => {
                let f = self.frames.pop().expect("checked");
                self.ctm = f.ctm;
                self.active_start = f.active_start;
                self.active_end = f.active_end;
                if let Some(gs) = f.gs {
                    self.gs = gs;
                }
                Ok(())
            }
        }
    }

    fn include(&mut self, name: &str, loc: &Loc) -> Result<(), Error> {
        let rel = Path::new(name);
        let path = if rel.is_absolute() {
            rel.to_path_buf()
        } else {
            let main = self.scene.base_dir.join(rel);
            let local = loc.dir().join(rel);
            if !main.exists() && local.exists() {
                local
            } else {
                main
            }
        };
        let canon = canonical(&path);
        if let Some(i) = self.toks.names.iter().position(|n| *n == canon) {
            let chain: Vec<String> = self.toks.names[i..]
                .iter()
                .map(|p| p.display().to_string())
                .chain(std::iter::once(canon.display().to_string()))
                .collect();
            return Err(Error::at(
                loc,
                format!(
                    "include loop: \"{name}\" is already being read ({})",
                    chain.join(" -> ")
                ),
            ));
        }
        if self.toks.stack.len() >= MAX_INCLUDE_DEPTH {
            return Err(Error::at(
                loc,
                format!("includes nested more than {MAX_INCLUDE_DEPTH} deep"),
            ));
        }
        let bytes = crate::error::read_regular_file(&path)
            .map_err(|e| Error::at(loc, format!("cannot read included file '{}': {e}", path.display())))?;
        self.scene.files.push(path.clone());
        // A token peeked before the include belongs to the including file: keep it first.
        let peeked = self.toks.peeked.take();
        self.toks.stack.push(Lexer::new(bytes, Arc::new(path)));
        self.toks.names.push(canon);
        self.toks.peeked = peeked;
        Ok(())
    }
}
