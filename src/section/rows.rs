//! A typed record as one row of a results table, and back: the per-seed tables of a section
//! are written from its records through serde and read back into them through serde, so no
//! section reads its own output by a column name.
//!
//! A record is a flat struct (or map) of numbers, flags, text and unit enum variants. Each
//! field becomes one column named after it, written as [`Cell`] writes it (a float as its
//! shortest round-trip text), so a table written this way has the same bytes as one built cell
//! by cell.

use crate::report::Cell;
use crate::{Error, Result};
use serde::de::DeserializeOwned;
use serde::ser::{self, Impossible, Serialize};
use std::fmt;

/// Why a value is not a flat record (a bug in the record's type, not a user error).
#[derive(Debug)]
pub struct NotFlat(String);

impl fmt::Display for NotFlat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for NotFlat {}
impl ser::Error for NotFlat {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        NotFlat(msg.to_string())
    }
}

/// The columns and cells of `record`, in field order.
pub fn to_row<T: Serialize + ?Sized>(record: &T) -> Result<(Vec<String>, Vec<Cell>)> {
    let mut row = RowSer::default();
    record
        .serialize(&mut row)
        .map_err(|e| Error::format("a per-seed record", e.to_string()))?;
    Ok((row.columns, row.cells))
}

/// Reads one row (`columns` and their `cells` as written in the CSV) into a record.
pub fn from_row<T: DeserializeOwned>(columns: &[String], cells: &[&str]) -> Result<T> {
    let header = csv::StringRecord::from(columns.to_vec());
    let record = csv::StringRecord::from(cells.to_vec());
    record
        .deserialize(Some(&header))
        .map_err(|e| Error::format("a per-seed row", e.to_string()))
}

#[derive(Default)]
struct RowSer {
    columns: Vec<String>,
    cells: Vec<Cell>,
}

fn not_flat<T>(what: &str) -> std::result::Result<T, NotFlat> {
    Err(NotFlat(format!(
        "a record must be a flat struct of numbers, flags, text and unit variants, not {what}"
    )))
}

impl<'a> ser::Serializer for &'a mut RowSer {
    type Ok = ();
    type Error = NotFlat;
    type SerializeSeq = Impossible<(), NotFlat>;
    type SerializeTuple = Impossible<(), NotFlat>;
    type SerializeTupleStruct = Impossible<(), NotFlat>;
    type SerializeTupleVariant = Impossible<(), NotFlat>;
    type SerializeMap = MapSer<'a>;
    type SerializeStruct = Self;
    type SerializeStructVariant = Impossible<(), NotFlat>;

    fn serialize_struct(self, _: &'static str, _: usize) -> std::result::Result<Self, NotFlat> {
        Ok(self)
    }
    fn serialize_map(self, _: Option<usize>) -> std::result::Result<MapSer<'a>, NotFlat> {
        Ok(MapSer {
            row: self,
            key: None,
        })
    }
    fn serialize_bool(self, _: bool) -> std::result::Result<(), NotFlat> {
        not_flat("a bare bool")
    }
    fn serialize_i8(self, _: i8) -> std::result::Result<(), NotFlat> {
        not_flat("a bare number")
    }
    fn serialize_i16(self, _: i16) -> std::result::Result<(), NotFlat> {
        not_flat("a bare number")
    }
    fn serialize_i32(self, _: i32) -> std::result::Result<(), NotFlat> {
        not_flat("a bare number")
    }
    fn serialize_i64(self, _: i64) -> std::result::Result<(), NotFlat> {
        not_flat("a bare number")
    }
    fn serialize_u8(self, _: u8) -> std::result::Result<(), NotFlat> {
        not_flat("a bare number")
    }
    fn serialize_u16(self, _: u16) -> std::result::Result<(), NotFlat> {
        not_flat("a bare number")
    }
    fn serialize_u32(self, _: u32) -> std::result::Result<(), NotFlat> {
        not_flat("a bare number")
    }
    fn serialize_u64(self, _: u64) -> std::result::Result<(), NotFlat> {
        not_flat("a bare number")
    }
    fn serialize_f32(self, _: f32) -> std::result::Result<(), NotFlat> {
        not_flat("a bare number")
    }
    fn serialize_f64(self, _: f64) -> std::result::Result<(), NotFlat> {
        not_flat("a bare number")
    }
    fn serialize_char(self, _: char) -> std::result::Result<(), NotFlat> {
        not_flat("a bare char")
    }
    fn serialize_str(self, _: &str) -> std::result::Result<(), NotFlat> {
        not_flat("a bare string")
    }
    fn serialize_bytes(self, _: &[u8]) -> std::result::Result<(), NotFlat> {
        not_flat("bytes")
    }
    fn serialize_none(self) -> std::result::Result<(), NotFlat> {
        not_flat("an option")
    }
    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> std::result::Result<(), NotFlat> {
        not_flat("an option")
    }
    fn serialize_unit(self) -> std::result::Result<(), NotFlat> {
        not_flat("()")
    }
    fn serialize_unit_struct(self, _: &'static str) -> std::result::Result<(), NotFlat> {
        not_flat("a unit struct")
    }
    fn serialize_unit_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
    ) -> std::result::Result<(), NotFlat> {
        not_flat("a bare variant")
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        v: &T,
    ) -> std::result::Result<(), NotFlat> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> std::result::Result<(), NotFlat> {
        not_flat("a newtype variant")
    }
    fn serialize_seq(self, _: Option<usize>) -> std::result::Result<Self::SerializeSeq, NotFlat> {
        not_flat("a sequence")
    }
    fn serialize_tuple(self, _: usize) -> std::result::Result<Self::SerializeTuple, NotFlat> {
        not_flat("a tuple")
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Self::SerializeTupleStruct, NotFlat> {
        not_flat("a tuple struct")
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Self::SerializeTupleVariant, NotFlat> {
        not_flat("a tuple variant")
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Self::SerializeStructVariant, NotFlat> {
        not_flat("a struct variant")
    }
}

impl ser::SerializeStruct for &mut RowSer {
    type Ok = ();
    type Error = NotFlat;
    fn serialize_field<T: ?Sized + Serialize>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> std::result::Result<(), NotFlat> {
        self.columns.push(key.to_string());
        self.cells.push(value.serialize(CellSer)?);
        Ok(())
    }
    fn end(self) -> std::result::Result<(), NotFlat> {
        Ok(())
    }
}

/// A record serialized as a map (a struct with a flattened part): keys are column names.
pub struct MapSer<'a> {
    row: &'a mut RowSer,
    key: Option<String>,
}

impl ser::SerializeMap for MapSer<'_> {
    type Ok = ();
    type Error = NotFlat;
    fn serialize_key<T: ?Sized + Serialize>(
        &mut self,
        key: &T,
    ) -> std::result::Result<(), NotFlat> {
        match key.serialize(CellSer)? {
            Cell::Str(k) => {
                self.key = Some(k);
                Ok(())
            }
            _ => not_flat("a map with keys other than text"),
        }
    }
    fn serialize_value<T: ?Sized + Serialize>(
        &mut self,
        value: &T,
    ) -> std::result::Result<(), NotFlat> {
        let key = self
            .key
            .take()
            .ok_or_else(|| NotFlat("a value without a key".into()))?;
        self.row.columns.push(key);
        self.row.cells.push(value.serialize(CellSer)?);
        Ok(())
    }
    fn end(self) -> std::result::Result<(), NotFlat> {
        Ok(())
    }
}

/// One field as one cell.
struct CellSer;

impl ser::Serializer for CellSer {
    type Ok = Cell;
    type Error = NotFlat;
    type SerializeSeq = Impossible<Cell, NotFlat>;
    type SerializeTuple = Impossible<Cell, NotFlat>;
    type SerializeTupleStruct = Impossible<Cell, NotFlat>;
    type SerializeTupleVariant = Impossible<Cell, NotFlat>;
    type SerializeMap = Impossible<Cell, NotFlat>;
    type SerializeStruct = Impossible<Cell, NotFlat>;
    type SerializeStructVariant = Impossible<Cell, NotFlat>;

    fn serialize_bool(self, v: bool) -> std::result::Result<Cell, NotFlat> {
        Ok(Cell::Bool(v))
    }
    fn serialize_i8(self, v: i8) -> std::result::Result<Cell, NotFlat> {
        Ok(Cell::Int(v.into()))
    }
    fn serialize_i16(self, v: i16) -> std::result::Result<Cell, NotFlat> {
        Ok(Cell::Int(v.into()))
    }
    fn serialize_i32(self, v: i32) -> std::result::Result<Cell, NotFlat> {
        Ok(Cell::Int(v.into()))
    }
    fn serialize_i64(self, v: i64) -> std::result::Result<Cell, NotFlat> {
        Ok(Cell::Int(v))
    }
    fn serialize_u8(self, v: u8) -> std::result::Result<Cell, NotFlat> {
        Ok(Cell::Int(v.into()))
    }
    fn serialize_u16(self, v: u16) -> std::result::Result<Cell, NotFlat> {
        Ok(Cell::Int(v.into()))
    }
    fn serialize_u32(self, v: u32) -> std::result::Result<Cell, NotFlat> {
        Ok(Cell::Int(v.into()))
    }
    fn serialize_u64(self, v: u64) -> std::result::Result<Cell, NotFlat> {
        Ok(Cell::from(v))
    }
    fn serialize_f32(self, v: f32) -> std::result::Result<Cell, NotFlat> {
        Ok(Cell::Float(v.into()))
    }
    fn serialize_f64(self, v: f64) -> std::result::Result<Cell, NotFlat> {
        Ok(Cell::Float(v))
    }
    fn serialize_char(self, v: char) -> std::result::Result<Cell, NotFlat> {
        Ok(Cell::Str(v.to_string()))
    }
    fn serialize_str(self, v: &str) -> std::result::Result<Cell, NotFlat> {
        Ok(Cell::Str(v.to_string()))
    }
    fn serialize_bytes(self, _: &[u8]) -> std::result::Result<Cell, NotFlat> {
        not_flat("bytes")
    }
    fn serialize_none(self) -> std::result::Result<Cell, NotFlat> {
        not_flat("an option")
    }
    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> std::result::Result<Cell, NotFlat> {
        not_flat("an option")
    }
    fn serialize_unit(self) -> std::result::Result<Cell, NotFlat> {
        not_flat("()")
    }
    fn serialize_unit_struct(self, _: &'static str) -> std::result::Result<Cell, NotFlat> {
        not_flat("a unit struct")
    }
    fn serialize_unit_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
    ) -> std::result::Result<Cell, NotFlat> {
        Ok(Cell::Str(variant.to_string()))
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        v: &T,
    ) -> std::result::Result<Cell, NotFlat> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> std::result::Result<Cell, NotFlat> {
        not_flat("a newtype variant")
    }
    fn serialize_seq(self, _: Option<usize>) -> std::result::Result<Self::SerializeSeq, NotFlat> {
        not_flat("a sequence (a curve belongs in the run's curves, not its record)")
    }
    fn serialize_tuple(self, _: usize) -> std::result::Result<Self::SerializeTuple, NotFlat> {
        not_flat("a tuple")
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Self::SerializeTupleStruct, NotFlat> {
        not_flat("a tuple struct")
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Self::SerializeTupleVariant, NotFlat> {
        not_flat("a tuple variant")
    }
    fn serialize_map(self, _: Option<usize>) -> std::result::Result<Self::SerializeMap, NotFlat> {
        not_flat("a nested map")
    }
    fn serialize_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Self::SerializeStruct, NotFlat> {
        not_flat("a nested struct")
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Self::SerializeStructVariant, NotFlat> {
        not_flat("a struct variant")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    #[serde(rename_all = "snake_case")]
    enum Arm {
        Plain,
        Shielded,
    }

    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    struct Rec {
        arm: Arm,
        seed: u64,
        falls: f64,
        goal: bool,
        note: String,
    }

    #[test]
    fn a_record_is_a_row_and_back_with_the_cells_a_table_writes() {
        let r = Rec {
            arm: Arm::Shielded,
            seed: u64::MAX,
            falls: 0.1 + 0.2,
            goal: true,
            note: "x".into(),
        };
        let (cols, cells) = to_row(&r).unwrap();
        assert_eq!(cols, ["arm", "seed", "falls", "goal", "note"]);
        let text: Vec<String> = cells.iter().map(Cell::to_csv).collect();
        assert_eq!(
            text,
            [
                "shielded",
                "18446744073709551615",
                "0.30000000000000004",
                "true",
                "x"
            ]
        );
        let back: Rec =
            from_row(&cols, &text.iter().map(String::as_str).collect::<Vec<_>>()).unwrap();
        assert_eq!(back, r);
        // A float column written as an integer still reads (older files, hand edits).
        let back: Rec = from_row(&cols, &["plain", "3", "100", "false", ""]).unwrap();
        assert_eq!((back.arm, back.falls), (Arm::Plain, 100.0));
    }

    #[test]
    fn a_curve_in_a_record_is_refused_by_name() {
        #[derive(serde::Serialize)]
        struct Bad {
            returns: Vec<f64>,
        }
        let e = to_row(&Bad { returns: vec![1.0] }).unwrap_err().to_string();
        assert!(e.contains("a sequence"), "{e}");
        let e = from_row::<Rec>(&["arm".into()], &["sideways"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("sideways") || e.contains("variant"), "{e}");
    }
}
