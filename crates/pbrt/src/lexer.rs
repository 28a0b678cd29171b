//! The tokenizer: quoted strings (with `\n`, `\t`, `\"`, `\\`, ... escapes), `[` and `]`,
//! bare numbers (`8.65485e-007`, `-.5`, `+1`), bare words (directive names, `true`/`false`),
//! and `#` comments to the end of the line (skipped; comments may contain any bytes).

use std::borrow::Cow;
use std::path::PathBuf;
use std::sync::Arc;

use crate::error::{Error, Loc};

/// What a token is.
#[derive(Debug, Clone, PartialEq)]
pub enum TokenKind {
    /// A quoted string, unescaped.
    Str(String),
    /// A bare number.
    Num(f64),
    /// A bare word that is not a number (a directive name, or `true`/`false`).
    Word(String),
    /// `[`.
    LBracket,
    /// `]`.
    RBracket,
}

impl TokenKind {
    /// A short description for error messages, e.g. `string "abc"` or `number 1.5`.
    pub fn describe(&self) -> String {
        fn clip(s: &str) -> String {
            if s.chars().count() > 40 {
                format!("{}...", s.chars().take(40).collect::<String>())
            } else {
                s.to_string()
            }
        }
        match self {
            TokenKind::Str(s) => format!("string \"{}\"", clip(s)),
            TokenKind::Num(n) => format!("number {n}"),
            TokenKind::Word(w) => format!("'{}'", clip(w)),
            TokenKind::LBracket => "'['".to_string(),
            TokenKind::RBracket => "']'".to_string(),
        }
    }
}

/// A token with the location of its first character.
#[derive(Debug, Clone, PartialEq)]
pub struct Token {
    /// The token.
    pub kind: TokenKind,
    /// Where it starts.
    pub loc: Loc,
}

/// A tokenizer over the bytes of one file.
#[derive(Debug)]
pub struct Lexer<'a> {
    src: Cow<'a, [u8]>,
    pos: usize,
    line: u32,
    col: u32,
    file: Arc<PathBuf>,
}

fn is_delim(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r' | b'"' | b'[' | b']' | b'#') || b == 0x0b || b == 0x0c
}

impl<'a> Lexer<'a> {
    /// A lexer over `src`, reporting locations in `file`. A leading UTF-8 byte-order mark is
    /// skipped.
    pub fn new(src: impl Into<Cow<'a, [u8]>>, file: Arc<PathBuf>) -> Lexer<'a> {
        let src = src.into();
        let pos = if src.starts_with(&[0xEF, 0xBB, 0xBF]) { 3 } else { 0 };
        Lexer {
            src,
            pos,
            line: 1,
            col: 1,
            file,
        }
    }

    /// The file this lexer reads.
    pub fn file(&self) -> &Arc<PathBuf> {
        &self.file
    }

    /// The current location (of the next unread byte).
    pub fn loc(&self) -> Loc {
        Loc::new(self.file.clone(), self.line, self.col)
    }

    fn bump(&mut self) -> Option<u8> {
        let b = *self.src.get(self.pos)?;
        self.pos += 1;
        if b == b'\n' {
            self.line = self.line.saturating_add(1);
            self.col = 1;
        } else if b & 0xC0 != 0x80 {
            self.col = self.col.saturating_add(1);
        }
        Some(b)
    }

    fn peek(&self) -> Option<u8> {
        self.src.get(self.pos).copied()
    }

    /// The next token, `Ok(None)` at the end of the input.
    pub fn next_token(&mut self) -> Result<Option<Token>, Error> {
        // Skip whitespace and comments.
        loop {
            match self.peek() {
                None => return Ok(None),
                Some(b' ' | b'\t' | b'\n' | b'\r' | 0x0b | 0x0c) => {
                    self.bump();
                }
                Some(b'#') => {
                    while let Some(b) = self.peek() {
                        if b == b'\n' {
                            break;
                        }
                        self.bump();
                    }
                }
                Some(_) => break,
            }
        }
        let loc = self.loc();
        let b = self.peek().unwrap_or(0);
        let kind = match b {
            b'[' => {
                self.bump();
                TokenKind::LBracket
            }
            b']' => {
                self.bump();
                TokenKind::RBracket
            }
            b'"' => {
                self.bump();
                TokenKind::Str(self.string(&loc)?)
            }
            _ => {
                let start = self.pos;
                while let Some(b) = self.peek() {
                    if is_delim(b) {
                        break;
                    }
                    self.bump();
                }
                let bytes = &self.src[start..self.pos];
                let word =
                    std::str::from_utf8(bytes).map_err(|_| Error::at(&loc, "invalid UTF-8 in the scene text"))?;
                if word
                    .bytes()
                    .next()
                    .is_some_and(|c| c.is_ascii_digit() || matches!(c, b'+' | b'-' | b'.'))
                {
                    TokenKind::Num(parse_number(word).ok_or_else(|| {
                        Error::at(
                            &loc,
                            format!("invalid number {}", TokenKind::Word(word.into()).describe()),
                        )
                    })?)
                } else {
                    TokenKind::Word(word.to_string())
                }
            }
        };
        Ok(Some(Token { kind, loc }))
    }

    fn string(&mut self, start: &Loc) -> Result<String, Error> {
        let mut out: Vec<u8> = Vec::new();
        loop {
            let here = self.loc();
            match self.bump() {
                None => {
                    return Err(Error::at(
                        start,
                        "unterminated string: end of file before the closing '\"'",
                    ))
                }
                Some(b'\n') => return Err(Error::at(start, "unterminated string: newline before the closing '\"'")),
                Some(b'"') => break,
                Some(b'\\') => {
                    let c = match self.bump() {
                        Some(b'b') => 0x08,
                        Some(b'f') => 0x0c,
                        Some(b'n') => b'\n',
                        Some(b'r') => b'\r',
                        Some(b't') => b'\t',
                        Some(b'\\') => b'\\',
                        Some(b'\'') => b'\'',
                        Some(b'"') => b'"',
                        None => {
                            return Err(Error::at(
                                start,
                                "unterminated string: end of file before the closing '\"'",
                            ))
                        }
                        Some(other) => {
                            let shown = if other.is_ascii_graphic() {
                                (other as char).to_string()
                            } else {
                                format!("\\x{other:02x}")
                            };
                            return Err(Error::at(
                                &here,
                                format!("unknown escape sequence '\\{shown}' in string"),
                            ));
                        }
                    };
                    out.push(c);
                }
                Some(b) => out.push(b),
            }
        }
        String::from_utf8(out).map_err(|_| Error::at(start, "invalid UTF-8 in quoted string"))
    }
}

/// Parses a bare number: only digits, `+`, `-`, `.`, `e`, `E`, and a finite result.
pub fn parse_number(s: &str) -> Option<f64> {
    if s.is_empty()
        || !s
            .bytes()
            .all(|c| c.is_ascii_digit() || matches!(c, b'+' | b'-' | b'.' | b'e' | b'E'))
    {
        return None;
    }
    let v: f64 = s.parse().ok()?;
    v.is_finite().then_some(v)
}
