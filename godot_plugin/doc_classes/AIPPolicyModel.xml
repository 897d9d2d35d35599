<?xml version="1.0" encoding="UTF-8" ?>
<class name="AIPPolicyModel" inherits="RefCounted" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
	<brief_description>
		An ONNX model run by ONNX Runtime, with its inputs and outputs checked.
	</brief_description>
	<description>
		A general ONNX runner for GDScript: float32 tensors in and out, batch 1, on the calling thread. [AIPFighter] uses the same core for policies.
	</description>
	<tutorials>
	</tutorials>
	<methods>
		<method name="get_input_names" qualifiers="const">
			<return type="Array" />
			<description>Names of the model's inputs.</description>
		</method>
		<method name="get_last_error" qualifiers="const">
			<return type="String" />
			<description>The last problem, or an empty string.</description>
		</method>
		<method name="get_last_run_usec" qualifiers="const">
			<return type="float" />
			<description>Microseconds the last [method run] took inside ONNX Runtime.</description>
		</method>
		<method name="get_metadata" qualifiers="const">
			<return type="Dictionary" />
			<description>The model's custom metadata.</description>
		</method>
		<method name="get_output_names" qualifiers="const">
			<return type="Array" />
			<description>Names of the model's outputs.</description>
		</method>
		<method name="is_loaded" qualifiers="const">
			<return type="bool" />
			<description>Whether a model is loaded.</description>
		</method>
		<method name="load">
			<return type="bool" />
			<param index="0" name="path" type="String" />
			<param index="1" name="expected_inputs" type="Dictionary" />
			<param index="2" name="expected_outputs" type="Dictionary" />
			<description>Loads [param path] and checks that its inputs and outputs have the given names and shapes ([code]{"obs": [1, 4]}[/code], -1 for any size; empty dictionaries skip the check). Returns [code]false[/code] and reports the reason otherwise.</description>
		</method>
		<method name="run">
			<return type="Dictionary" />
			<param index="0" name="inputs" type="Dictionary" />
			<description>Runs the model on [code]{name: PackedFloat32Array}[/code] and returns [code]{name: PackedFloat32Array}[/code]; an empty dictionary (with the reason reported) when an input is missing or has the wrong size.</description>
		</method>
	</methods>
</class>
