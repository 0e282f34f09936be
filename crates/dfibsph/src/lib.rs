pub mod analysis; pub mod output;
