#version 450
// Depth only: no colour output.
void main() {
}
